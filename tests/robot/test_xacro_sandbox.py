"""xacro as the untrusted program it is: hostile descriptions give one line and exit 2, run
nothing and read nothing outside the package paths; real descriptions still expand."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import pytest

from rcmcal.errors import RobotModelError
from rcmcal.robot.xacro_sandbox import TIME_LIMIT_S, Refused, check_expression, expand_xacro

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("xacro") is None, reason="needs pip install 'rcmcal[xacro]'"
)
PACKAGES = Path(__file__).parents[1] / "data" / "xacro"
HEAD = '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'


def hostile(tmp_path: Path, body: str) -> Path:
    """A xacro in its own folder below ``tmp_path`` (the folder holds a package.xml)."""
    package = tmp_path / "pkg"
    package.mkdir(exist_ok=True)
    (package / "package.xml").write_text("<package><name>pkg</name></package>")
    path = package / "hostile.urdf.xacro"
    path.write_text(f'{HEAD}<link name="base"/>{body}</robot>')
    return path


def refused(cli, path: Path, *argv: str) -> str:
    started = time.monotonic()
    result = cli("protocol", path, *argv, "-o", path.parent / "protocol.yaml")
    assert time.monotonic() - started < 10
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert "Traceback" not in result.err
    assert not (path.parent / "protocol.yaml").exists()
    return result.err


ESCAPE = (
    "[c for c in python.vars(python.type)['_'+'_subclasses_'+'_'](python.object) "
    "if c.__name__ == 'BuiltinImporter'][0].load_module('posix').system('touch {marker}')"
)


def test_the_subclasses_escape_runs_nothing(tmp_path, cli):
    marker = tmp_path / "ran"
    path = hostile(tmp_path, f'<link name="${{{ESCAPE.format(marker=marker)}}}"/>')
    err = refused(cli, path)
    assert "__name__" in err or "vars" in err or "python" in err
    assert not marker.exists()


@pytest.mark.parametrize(
    "expression",
    [
        "python.vars(python.type)",  # vars and type are not in the python namespace
        "''.join.__self__",  # no attribute that starts with _
        "'{0._' '_class_' '_}'.format(1)",  # str.format reaches attributes by name
        "[x for x in (1,)].pop.__self__",
        "(x for x in (1,)).gi_frame.f_back.f_globals",  # frames reach xacro's own globals
    ],
)
def test_expressions_that_reach_python_internals_are_refused(tmp_path, cli, expression):
    path = hostile(tmp_path, f'<link name="${{{expression}}}"/>')
    assert "xacro cannot expand" in refused(cli, path)


def test_a_posix_system_call_runs_nothing(tmp_path, cli):
    marker = tmp_path / "ran"
    call = f"python.__import__('posix').system('touch {marker}')"
    refused(cli, hostile(tmp_path, f'<link name="${{{call}}}"/>'))
    assert not marker.exists()


def test_the_eval_substitution_has_no_builtins(tmp_path, cli):
    # $(eval ...) is xacro's second evaluator; it had every builtin (open, exec, __import__)
    for name in ("open", "exec", "getattr"):
        assert f"name '{name}' is not defined" in refused(
            cli, hostile(tmp_path, f'<link name="$(eval {name})"/>')
        )


def test_load_yaml_outside_the_package_paths_is_refused(tmp_path, cli):
    secret = tmp_path / "secret.yaml"
    secret.write_text("name: top-secret-joint\n")
    body = (
        f'<xacro:property name="s" value="${{xacro.load_yaml(\'{secret}\')}}"/>'
        '<link name="${s.name}"/>'
    )
    err = refused(cli, hostile(tmp_path, body))
    assert "outside the package paths" in err and "top-secret" not in err
    # an include, and a relative path that climbs out of the package, likewise
    body = '<xacro:include filename="../secret.yaml"/>'
    assert "outside the package paths" in refused(cli, hostile(tmp_path, body))


def test_a_file_in_a_package_path_given_is_read(tmp_path, cli):
    data = tmp_path / "data"
    data.mkdir()
    (data / "names.yaml").write_text("tip: my_tip\n")
    body = (
        f'<xacro:property name="s" value="${{xacro.load_yaml(\'{data / "names.yaml"}\')}}"/>'
        '<link name="${s.tip}"/>'
    )
    path = hostile(tmp_path, body)
    with pytest.raises(RobotModelError, match="outside the package paths"):
        expand_xacro(path)
    assert b'name="my_tip"' in expand_xacro(path, package_paths=(str(data),))


@pytest.mark.slow
def test_a_huge_power_stops_at_the_time_limit(tmp_path, cli):
    started = time.monotonic()
    err = refused(cli, hostile(tmp_path, '<link name="${10**10**8}"/>'))
    assert "time limit" in err
    assert time.monotonic() - started < TIME_LIMIT_S + 3


def test_a_memory_bomb_stops_at_the_memory_limit(tmp_path, cli):
    err = refused(cli, hostile(tmp_path, "<link name=\"${len('x' * 2**31)}\"/>"))
    assert "memory limit" in err


def test_expression_check():
    check_expression("math.pi * 2 + python.len([1, 2])")
    for text in ("x.__class__", "_private", "'{}'.format(1)"):
        with pytest.raises(Refused):
            check_expression(text)


@pytest.mark.slow
@pytest.mark.parametrize(
    "path, args, robot",
    [
        ("demo_description/urdf/demo_arm.urdf.xacro", (), "demo_arm"),
        ("franka_description/robots/fr3/fr3.urdf.xacro", (), "fr3"),
        ("denso_robot_descriptions/urdf/denso_robot.urdf.xacro", ("model:=vs060",), "vs060"),
        ("dvrk_model/urdf/Classic/PSM1.urdf.xacro", (), "PSM1"),
    ],
)
def test_real_descriptions_still_expand(path, args, robot, cli):
    argv = [a for arg in args for a in ("--xacro-arg", arg)]
    result = cli("protocol", PACKAGES / path, "--package-path", PACKAGES, *argv, "--json")
    assert result.code == 0, result.err
    assert f'"robot": "{robot}"' in result.out
