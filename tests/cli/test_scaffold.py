"""``rcmcal new-plugin``: the scaffolded package, and the whole path from a public URDF (one of
``example-robot-data``'s, which we did not write) to a pip-installed plugin in a clean virtual
environment, with a deliberately broken plugin installed beside it.

The public URDF is found in an installed ``example-robot-data``, else in a cache
(``$RCMCAL_TEST_CACHE``, default ``~/.cache/rcmcal-tests``), else downloaded once with
``pip download`` (it is not a dependency of rcmcal); offline, those tests are skipped.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
import importlib.util
import json
import os
import re
import shutil
import site
import subprocess
import sys
import tempfile
import venv
import zipfile
from pathlib import Path

import pytest
import tomllib

from rcmcal.cli.scaffold import ScaffoldError, names_for, scaffold_plugin
from rcmcal.robot.model import RobotModel
from rcmcal.testing import check_plugin

ROOT = Path(__file__).resolve().parents[2]
ARM_URDF = ROOT / "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf"
CACHE = Path(os.environ.get("RCMCAL_TEST_CACHE", Path.home() / ".cache" / "rcmcal-tests"))
PUBLIC_URDF = "ur5_robot.urdf"  # Universal Robots UR5, from example-robot-data (BSD-3-Clause)
PUBLIC_ROBOT = "ur5-needle"


def rcmcal(*args: str, cwd: Path | None = None, python: str = sys.executable, env=None):  # noqa: ANN001
    return subprocess.run(
        [python, "-m", "rcmcal", *args], capture_output=True, text=True, cwd=cwd, env=env
    )


# -- the scaffold itself (fast: the example arm's URDF) ------------------------------------


@pytest.fixture
def scaffolded(tmp_path, monkeypatch):
    result = scaffold_plugin("bench-arm", ARM_URDF, tmp_path / "pkg")
    monkeypatch.syspath_prepend(str(result.directory / "src"))
    importlib.invalidate_caches()
    yield result, importlib.import_module(result.module)
    sys.modules.pop(result.module, None)


def test_names_of_the_package():
    assert names_for("ur5-needle") == ("rcmcal-ur5-needle", "rcmcal_ur5_needle")
    assert names_for("arm_2") == ("rcmcal-arm-2", "rcmcal_arm_2")
    for bad in ("UR5", "5arm", "arm--x", "arm.x", ""):
        with pytest.raises(ScaffoldError, match="use lowercase letters"):
            names_for(bad)


def test_the_package_layout(scaffolded):
    result, _ = scaffolded
    root = result.directory
    written = sorted(p.relative_to(root).as_posix() for p in result.files)
    assert written == [
        "README.md",
        "pyproject.toml",
        "src/rcmcal_bench_arm/__init__.py",
        "src/rcmcal_bench_arm/urdf/example_arm.urdf",
        "tests/test_rcmcal_bench_arm.py",
    ]
    pyproject = tomllib.loads((root / "pyproject.toml").read_text())
    assert pyproject["project"]["name"] == "rcmcal-bench-arm"
    assert pyproject["project"]["entry-points"]["rcmcal"] == {"bench-arm": "rcmcal_bench_arm"}
    assert pyproject["tool"]["setuptools"]["package-data"] == {"rcmcal_bench_arm": ["urdf/*.urdf"]}
    assert (root / "src/rcmcal_bench_arm/urdf/example_arm.urdf").read_bytes() == (
        ARM_URDF.read_bytes()
    )
    assert "pip install -e '.[test]'" in (root / "README.md").read_text()


def test_the_robot_module_meets_the_contract(scaffolded):
    result, module = scaffolded
    reports = check_plugin(module)
    assert list(reports) == ["bench-arm"]
    assert reports["bench-arm"].ok and not reports["bench-arm"].problems
    spec = module.rcmcal_robots()[0]
    assert Path(spec.urdf).is_file() and Path(spec.urdf).parent.name == "urdf"
    # the module holds exactly what was derived (the URDF now the packaged copy)
    assert spec == dataclasses.replace(result.spec, urdf=spec.urdf)


def test_what_is_derived_from_the_urdf(scaffolded):
    result, module = scaffolded
    model = RobotModel.load(ARM_URDF)
    assert module.TIP_FRAME == model.longest_chain_end() == "needle_tip"
    assert module.NEEDLE_AXIS == (0.0, 0.0, 1.0)
    assert set(module.HOME) == set(model.joint_names)
    assert not model.limit_violations(model.configuration(module.home_si()))
    # the tool: the fixed joints after the last movable joint (holder, needle); the joint that
    # places the tip spans its translation
    assert module.INSTRUMENT_PARAMETERS == ("needle.x", "needle.y", "needle.z")
    assert module.PLANES == () and module.ALIASES == {}
    assert (module.NEEDLE_LENGTH_MM, module.RCM_DISTANCE_MM) == (35.0, 20.0)


def test_every_decision_is_marked_for_the_author(scaffolded):
    result, _ = scaffolded
    text = (result.directory / "src" / result.module / "__init__.py").read_text()
    for name in (
        "DESCRIPTION",
        "TIP_FRAME",
        "NEEDLE_AXIS",
        "HOME",
        "ALIASES",
        "INSTRUMENT_PARAMETERS",
        "PLANES",
        "NEEDLE_LENGTH_MM",
    ):
        block = text.split(f"\n{name}")[0].rsplit("\n\n", 1)[-1]
        assert "# TODO(author):" in block, name
    assert len(result.todos) == 8


@pytest.mark.slow
def test_the_generated_code_is_lint_clean(scaffolded):
    ruff = shutil.which("ruff") or shutil.which("ruff", path=str(Path(sys.executable).parent))
    if ruff is None:
        pytest.skip("ruff is not installed")
    result, _ = scaffolded
    for command in (["check"], ["format", "--check"]):
        done = subprocess.run(
            [ruff, *command, "--isolated", "--line-length", "100", str(result.directory)],
            capture_output=True,
            text=True,
            cwd=result.directory,  # as the author sees it: rcmcal third-party, the plugin first
        )
        assert done.returncode == 0, done.stdout + done.stderr


def test_the_cli_scaffolds_and_says_what_next(tmp_path, cli, monkeypatch):
    (tmp_path / "empty").mkdir()  # an existing empty folder is fine
    monkeypatch.chdir(tmp_path)
    done = cli("new-plugin", "bench-arm", "--urdf", ARM_URDF, "-o", "empty")
    assert done.code == 0, done.err
    assert "TODO(author)" in done.out and "rcmcal protocol bench-arm" in done.out
    assert (tmp_path / "empty/src/rcmcal_bench_arm/__init__.py").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]  # no staging folder left


def test_the_default_output_folder(tmp_path, cli, monkeypatch):
    monkeypatch.chdir(tmp_path)
    done = cli("new-plugin", "bench-arm", "--urdf", ARM_URDF)
    assert done.code == 0, done.err
    assert (tmp_path / "rcmcal-bench-arm/pyproject.toml").is_file()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["bench-arm", "-o", "full"], "full exists and is not empty; refusing to overwrite it"),
        (["Bench", "-o", "new"], "robot name 'Bench': use lowercase letters"),
        (["vs060", "-o", "new"], "a robot named 'vs060' is already registered"),
        (["bench-arm", "-o", "new", "--tip-frame", "nope"], "frame 'nope' does not exist"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message, cli, monkeypatch):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    monkeypatch.chdir(tmp_path)
    done = cli("new-plugin", args[0], "--urdf", ARM_URDF, *args[1:])
    assert done.code == 2
    assert "Traceback" not in done.err and len(done.err_lines) == 1
    assert message in done.err
    assert (tmp_path / "full" / "keep.txt").read_text() == "mine"  # nothing overwritten
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]  # nothing else written


def test_a_urdf_rcmcal_cannot_use(tmp_path, cli, monkeypatch):
    short = tmp_path / "short.urdf"
    text = ARM_URDF.read_text()
    for joint in ("forearm_roll", "wrist_roll"):  # 4 movable joints are too few
        text = re.sub(rf'(<joint name="{joint}" type=)"revolute"', r'\1"fixed"', text)
    short.write_text(text)
    monkeypatch.chdir(tmp_path)
    done = cli("new-plugin", "short", "--urdf", short, "-o", "x")
    assert done.code == 2 and "4 movable joint(s)" in done.err
    done = cli("new-plugin", "short", "--urdf", "none.urdf", "-o", "x")
    assert done.code == 2 and "URDF file not found: none.urdf" in done.err
    assert not (tmp_path / "x").exists()


# -- a public URDF, pip-installed in a clean environment -----------------------------------


def _installed_example_robot_data(name: str) -> Path | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    for file in dist.files or []:
        if file.name == name:
            return Path(dist.locate_file(file))
    return None


def public_urdf(name: str = PUBLIC_URDF) -> Path:
    """A URDF from example-robot-data: installed, cached, or downloaded once (else skip)."""
    cached = CACHE / "example-robot-data" / name
    if cached.is_file():
        return cached
    installed = _installed_example_robot_data(name)
    if installed is not None and installed.is_file():
        return installed
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "pip", "download", "example-robot-data", "--no-deps"]
        command += ["--only-binary", ":all:", "-d", tmp, "-q"]
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=600)
        except subprocess.TimeoutExpired:
            pytest.skip("example-robot-data: pip download timed out (offline?)")
        wheels = list(Path(tmp).glob("example_robot_data-*.whl"))
        if done.returncode != 0 or not wheels:
            reason = (done.stderr.strip().splitlines() or ["no wheel"])[-1]
            pytest.skip(f"example-robot-data cannot be downloaded (offline?): {reason}")
        cached.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(wheels[0]) as wheel:
            urdfs = [n for n in wheel.namelist() if n.endswith(".urdf") and "/ur_description/" in n]
            for member in urdfs:
                (cached.parent / Path(member).name).write_bytes(wheel.read(member))
        (cached.parent / "SOURCE.txt").write_text(f"{wheels[0].name}: ur_description URDFs\n")
    if not cached.is_file():
        pytest.skip(f"{name} is not in the downloaded example-robot-data")
    return cached


BROKEN_MODULE = 'raise ImportError("this plugin is broken on purpose")\n'
BROKEN_PYPROJECT = """\
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "rcmcal-broken-on-purpose"
version = "0.0.1"

[project.entry-points.rcmcal]
broken = "rcmcal_broken_on_purpose"

[tool.setuptools.packages.find]
where = ["src"]
"""


BUILD_BACKEND = "setuptools>=70.1"  # builds wheels by itself (older ones need `wheel` too)


def _can_build_here() -> bool:
    """This environment's setuptools builds wheels without downloading anything."""
    try:
        import setuptools
    except ImportError:
        return False
    version = tuple(int(p) for p in re.findall(r"\d+", setuptools.__version__)[:2])
    return version >= (70, 1) or importlib.util.find_spec("wheel") is not None


def build_backend_path() -> str | None:
    """A folder to put on PYTHONPATH so pip can build without isolation: none needed when
    this environment can build; else a cached ``pip install --target`` of setuptools (one
    download per machine, instead of one isolated build environment per package)."""
    if _can_build_here():
        return ""
    target = CACHE / f"build-backend-py{sys.version_info[0]}{sys.version_info[1]}"
    if not (target / "setuptools").is_dir():
        partial = target.with_name(target.name + ".part")
        shutil.rmtree(partial, ignore_errors=True)
        command = [sys.executable, "-m", "pip", "install", "-q", "--target", str(partial)]
        done = subprocess.run([*command, BUILD_BACKEND], capture_output=True, text=True)
        if done.returncode != 0:
            return None
        shutil.rmtree(target, ignore_errors=True)
        partial.rename(target)
    return str(target)


class CleanEnv:
    """A fresh virtual environment that reuses this one's installed packages (rcmcal and its
    dependencies) through a .pth file, and installs only what the test puts in it."""

    def __init__(self, root: Path) -> None:
        venv.EnvBuilder(with_pip=False, symlinks=os.name != "nt").create(root)
        self.root = root
        bin_dir = "Scripts" if os.name == "nt" else "bin"
        self.python = str(root / bin_dir / ("python.exe" if os.name == "nt" else "python"))
        purelib = subprocess.run(
            [self.python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        self.site_packages = Path(purelib)
        parents = [p for p in site.getsitepackages() if Path(p).is_dir()]
        lines = "".join(f"import site; site.addsitedir({p!r})\n" for p in parents)
        (self.site_packages / "_rcmcal_test_parent_env.pth").write_text(lines)
        self.env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
        self.env.pop("RCMCAL_STRICT_PLUGINS", None)

    def pip_install(self, *paths: Path) -> None:
        command = [self.python, "-m", "pip", "install", "-q", "--no-input", *map(str, paths)]
        env = dict(self.env)
        backend = build_backend_path()
        if backend is not None:  # else pip fetches the backend itself (isolated builds)
            command.insert(5, "--no-build-isolation")
            if backend:
                env["PYTHONPATH"] = backend
        done = subprocess.run(command, capture_output=True, text=True, env=env)
        if done.returncode != 0:
            text = done.stdout + done.stderr
            if re.search(r"(?i)no matching distribution|connection|network|resolve", text):
                pytest.skip(f"cannot fetch the build backend (offline?): {text.strip()[-300:]}")
            raise AssertionError(f"pip install failed:\n{text}")

    def rcmcal(self, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
        return rcmcal(*args, cwd=cwd, python=self.python, env=self.env)


EXAMPLE_PLUGIN = ROOT / "examples" / "rcmcal-example-arm"


_INSTALLED: list[tuple[CleanEnv, Path]] = []  # built once per session, for every test module


@pytest.fixture(scope="session")
def installed(tmp_path_factory):
    """A clean environment with three plugins pip-installed (as wheels): the UR5 scaffolded
    into a plugin, the example third-party plugin of examples/, and a broken plugin.

    Other test modules import this fixture; the environment is built once for all of them."""
    if not _INSTALLED:
        _INSTALLED.append(_build_installed(tmp_path_factory))
    return _INSTALLED[0]


def _build_installed(tmp_path_factory) -> tuple[CleanEnv, Path]:  # noqa: ANN001
    urdf = public_urdf()
    work = tmp_path_factory.mktemp("public-plugin")
    done = rcmcal("new-plugin", PUBLIC_ROBOT, "--urdf", str(urdf), "-o", "plugin", cwd=work)
    assert done.returncode == 0, done.stderr
    broken = work / "broken"
    (broken / "src" / "rcmcal_broken_on_purpose").mkdir(parents=True)
    (broken / "src" / "rcmcal_broken_on_purpose" / "__init__.py").write_text(BROKEN_MODULE)
    (broken / "pyproject.toml").write_text(BROKEN_PYPROJECT)
    # a copy: pip builds in the source tree (build/, *.egg-info), which must stay clean
    example = work / "example-arm"
    ignore = shutil.ignore_patterns("build", "*.egg-info", "__pycache__", ".pytest_cache")
    shutil.copytree(EXAMPLE_PLUGIN, example, ignore=ignore)
    env = CleanEnv(work / "venv")
    env.pip_install(work / "plugin", broken, example)
    return env, work


@pytest.mark.slow
def test_the_installed_plugin_appears_in_rcmcal_robots(installed):
    env, work = installed
    done = env.rcmcal("robots", "--json", cwd=work)
    assert done.returncode == 0, done.stderr
    rows = {row["name"]: row for row in json.loads(done.stdout)}
    row = rows[PUBLIC_ROBOT]
    assert row["plugin"] == PUBLIC_ROBOT and row["dof"] == 6 and row["tip_frame"] == "tool0"
    # the URDF is package data of the installed wheel, not the scaffold's source folder
    assert Path(row["urdf"]).is_relative_to(env.site_packages), row["urdf"]
    assert {"eye5dof", "vs060"} <= set(rows)
    assert "broken on purpose" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.slow
def test_the_broken_plugin_is_reported_and_skipped(installed):
    env, work = installed
    done = env.rcmcal("plugins", "--json", cwd=work)
    assert done.returncode == 0, done.stderr
    rows = {row["name"]: row for row in json.loads(done.stdout)}
    broken = rows["broken"]
    assert broken["status"] == "failed" and broken["distribution"] == "rcmcal-broken-on-purpose"
    assert "ImportError: this plugin is broken on purpose" in broken["error"]
    good = rows[PUBLIC_ROBOT]
    assert good["status"] == "loaded" and good["distribution"] == "rcmcal-ur5-needle"
    assert good["provides"] == [f"robot:{PUBLIC_ROBOT}"] and good["version"] == "0.1.0"
    table = env.rcmcal("plugins", cwd=work)
    assert table.returncode == 0 and "failed: ImportError" in table.stdout


@pytest.mark.slow
def test_every_command_still_works_beside_the_broken_plugin(installed):
    env, work = installed
    done = env.rcmcal("--help", cwd=work)
    assert done.returncode == 0
    commands = re.findall(r"^    (\S+)\s", done.stdout.split("positional arguments:")[1], re.M)
    assert {"robots", "plugins", "trajectory", "new-plugin"} <= set(commands)
    # every command's --help, in one process (each import of rcmcal costs a second)
    script = (
        "import contextlib, io, json, sys\n"
        "from rcmcal.cli.main import main\n"
        "codes = {}\n"
        "for command in sys.argv[1:]:\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        try:\n"
        "            codes[command] = main([command, '--help'])\n"
        "        except SystemExit as exc:\n"
        "            codes[command] = exc.code\n"
        "print(json.dumps(codes))\n"
    )
    helps = subprocess.run(
        [env.python, "-c", script, *commands], capture_output=True, text=True, env=env.env
    )
    assert helps.returncode == 0 and "Traceback" not in helps.stderr, helps.stderr
    assert json.loads(helps.stdout) == dict.fromkeys(commands, 0)
    trajectory = env.rcmcal("trajectory", "vs060", "--plane", "xz", "-o", "vs060.csv", cwd=work)
    assert trajectory.returncode == 0, trajectory.stderr


@pytest.mark.slow
def test_rcmcal_protocol_and_the_maneuver_on_the_installed_plugin(installed):
    env, work = installed
    help_text = env.rcmcal("--help", cwd=work).stdout
    planes = ["plane1", "plane2"]  # derived at the scaffold's home pose (needle not axis-aligned)
    if re.search(r"^    protocol\s", help_text, re.M):
        done = env.rcmcal("protocol", PUBLIC_ROBOT, "--json", "-o", "protocol.yaml", cwd=work)
        assert done.returncode == 0, done.stderr
        protocol = json.loads(done.stdout)
        assert protocol["robot"] == PUBLIC_ROBOT and protocol["dof"] == 6
        planes = [plane["name"] for plane in protocol["planes"]]
        assert len(planes) == 2 and (work / "protocol.yaml").is_file()
    for plane in planes:
        done = env.rcmcal("trajectory", PUBLIC_ROBOT, "--plane", plane, "-o", "t.csv", cwd=work)
        assert done.returncode == 0, done.stderr


@pytest.mark.slow
def test_the_scaffolded_tests_pass_in_the_clean_environment(installed):
    env, work = installed
    done = subprocess.run(
        [env.python, "-m", "pytest", "-o", "addopts=", "-p", "no:cacheprovider", "tests"],
        capture_output=True,
        text=True,
        cwd=work / "plugin",
        env=env.env,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert " 2 passed" in done.stdout, done.stdout


@pytest.mark.slow
def test_the_public_urdf_is_not_ours():
    urdf = public_urdf()
    text = urdf.read_text()
    assert '<robot name="ur5"' in text and "autogenerated by xacro" in text


# -- hostile names: data, never code -------------------------------------------------------


@pytest.mark.slow
def test_hostile_urdf_names_are_data_not_code(tmp_path, cli, monkeypatch):
    from tests.hostile_inputs import hostile_names, hostile_urdf

    marker = tmp_path / "injected"
    urdf = hostile_urdf(tmp_path / 'my "arm"\n.urdf', marker)
    model = RobotModel.load(urdf)
    done = cli("new-plugin", "hostile-arm", "--urdf", urdf, "-o", tmp_path / "pkg")
    assert done.code == 0, done.err
    package = tmp_path / "pkg"
    for path in package.rglob("*.py"):
        compile(path.read_text(encoding="utf-8"), str(path), "exec")
    tomllib.loads((package / "pyproject.toml").read_text())
    monkeypatch.syspath_prepend(str(package / "src"))
    importlib.invalidate_caches()
    try:
        module = importlib.import_module("rcmcal_hostile_arm")
        assert (
            module.TIP_FRAME == model.longest_chain_end() == hostile_names(marker)["close-and-run"]
        )
        assert set(module.HOME) == set(model.joint_names)
        assert module.URDF_FILE.isascii() and "\n" not in module.DESCRIPTION
        check_plugin(module)
    finally:
        sys.modules.pop("rcmcal_hostile_arm", None)
    # the package's own tests, as its author runs them (no install needed: src on the path)
    env = {k: v for k, v in os.environ.items() if k != "RCMCAL_STRICT_PLUGINS"}
    env["PYTHONPATH"] = os.pathsep.join([str(package / "src"), str(ROOT)])
    tests = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-o", "addopts=", "-p", "no:cacheprovider", "tests"],
        capture_output=True,
        text=True,
        cwd=package,
        env=env,
        timeout=300,
    )
    assert tests.returncode == 0 and "2 passed" in tests.stdout, tests.stdout + tests.stderr
    assert not marker.exists()  # no injected statement ever ran


@pytest.mark.parametrize(
    "name", ["a" * 300, "arm\nimport os", "arm'", 'arm"""', "arm\\x", "arm\u00e9", ""]
)
def test_hostile_robot_names_are_one_line_and_write_nothing(tmp_path, cli, name):
    done = cli("new-plugin", name, "--urdf", ARM_URDF, "-o", tmp_path / "pkg")
    assert done.code == 2 and len(done.err_lines) == 1, done.err
    assert "Traceback" not in done.err and not (tmp_path / "pkg").exists()
    assert list(tmp_path.iterdir()) == []
