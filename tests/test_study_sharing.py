"""What a study shares between samples: the nominal software model's maneuvers, analyzer and
sensitivity are computed once per worker; each sample solves only its updated models' sweeps,
and sharing never changes a sample's row."""

from __future__ import annotations

import pytest

from rcmcal.rcm import RcmController
from rcmcal.study import runner
from rcmcal.study.fast_model import load_fast_model
from rcmcal.study.runner import StudyConfig, build_protocol, run_sample
from rcmcal.study.tolerances import default_tolerances, to_document


@pytest.fixture(scope="module")
def config():
    protocol, setup = build_protocol("eye5dof", None, 0.5, 1.0)
    return StudyConfig(
        "eye5dof",
        protocol,
        to_document(default_tolerances(setup)),
        "fast",
        load_fast_model().to_document(),
    )


def _sweeps(monkeypatch) -> list[int]:
    calls: list[int] = []
    original = RcmController._solve_sweep

    def counting(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(RcmController, "_solve_sweep", counting)
    return calls


def test_each_sample_solves_only_its_updated_models(config, monkeypatch):
    runner._CONTEXTS.clear()  # a fresh worker (other tests may have run these seeds)
    run_sample(config, 10**6)  # warm-up: the nominal maneuvers, analyzer and sensitivity
    calls = _sweeps(monkeypatch)
    rows = [run_sample(config, seed) for seed in range(4)]
    planes = [s["plane"] for s in config.protocol["steps"]]
    # every maneuver after a plane's first runs an updated (sample-specific) software model
    updated = sum(r[f"maneuvers_{p}"] - 1 for r in rows for p in planes)
    assert all(r["success"] for r in rows)
    assert updated >= len(rows)  # each sample updated at least once
    assert len(calls) == updated


def test_sharing_does_not_change_a_row(config):
    warm = run_sample(config, 7)
    runner._CONTEXTS.clear()  # a fresh worker: nothing shared yet
    cold = run_sample(config, 7)
    for key in warm:
        if key != "elapsed_s":
            assert warm[key] == cold[key], key
