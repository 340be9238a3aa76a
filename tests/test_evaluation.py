"""The full-channel evaluation runner."""

from __future__ import annotations

import csv

import numpy as np
from test_env import heading_keeper

from navsim.evaluation import SERIES_COLUMNS, evaluate_policy


def test_evaluation_runner_records_and_summarises(tmp_path):
    result = evaluate_policy(heading_keeper, "straight", ["calm", "calm"], dt=0.5)
    assert len(result.summaries) == 2
    s = result.summaries[0]
    assert s.reason == "channel_end" and not s.collided and s.fraction_reached == 1.0
    assert s.min_margin_distance_m > 50.0 and s.max_drift_deg < 5.0
    series = result.series[0]
    assert series.shape[1] == len(SERIES_COLUMNS)
    t = series[:, 0]
    assert np.allclose(np.diff(t), 1.0)  # every second
    assert series[:, -1].sum() == s.duration_s / 10.0 + 1  # control steps flagged (plus the start)
    d = np.minimum(series[1:, 10], series[1:, 11])
    assert abs(d.min() - s.min_margin_distance_m) < 1e-3
    csv_path, npz_path = result.save(tmp_path)
    with csv_path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:2] == ["vessel", "scenario"] and len(rows) == 1 + sum(len(x) for x in result.series)
    data = np.load(npz_path)
    assert data["series_1"].shape == result.series[1].shape


def test_evaluation_reports_a_collision():
    result = evaluate_policy(lambda obs: np.full(len(obs), 2), "s-curve", ["calm"], dt=0.5)
    s = result.summaries[0]
    assert s.collided and s.reason == "collision" and s.min_margin_distance_m == 0.0
    assert 0.0 < s.fraction_reached < 1.0
