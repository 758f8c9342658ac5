"""What a study shares between samples: the nominal software model's maneuvers, analyzer and
sensitivity are computed once per worker; each sample solves only its updated models' sweeps,
and sharing never changes a sample's row."""

from __future__ import annotations

from rcmcal.robot.rcm import RcmController
from rcmcal.study import runner
from rcmcal.study.runner import run_sample


def _sweeps(monkeypatch) -> list[int]:
    calls: list[int] = []
    original = RcmController._solve_sweep

    def counting(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(RcmController, "_solve_sweep", counting)
    return calls


def test_each_sample_solves_only_its_updated_models(fast_config, monkeypatch):
    runner._CONTEXTS.clear()  # a fresh worker (other tests may have run these seeds)
    run_sample(fast_config, 10**6)  # warm-up: the nominal maneuvers, analyzer and sensitivity
    calls = _sweeps(monkeypatch)
    rows = [run_sample(fast_config, seed) for seed in range(4)]
    planes = [s["plane"] for s in fast_config.protocol["steps"]]
    # every maneuver after a plane's first runs an updated (sample-specific) software model
    updated = sum(r[f"maneuvers_{p}"] - 1 for r in rows for p in planes)
    assert all(r["success"] for r in rows)
    assert updated >= len(rows)  # each sample updated at least once
    assert len(calls) == updated


def test_sharing_does_not_change_a_row(fast_config):
    warm = run_sample(fast_config, 7)
    runner._CONTEXTS.clear()  # a fresh worker: nothing shared yet
    cold = run_sample(fast_config, 7)
    for key in warm:
        if key != "elapsed_s":
            assert warm[key] == cold[key], key
