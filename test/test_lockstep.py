"""Lock-step evaluation through the running suite: ``evaluate --live`` starts the suite with
sim time, replays a shipped bag one tick at a time, and scores what came back."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

from affordance_predictor.bags import read_bag_messages

BAGS = Path(__file__).resolve().parents[1] / "bags"


def _rows(path: Path) -> dict:
    with path.open() as f:
        return {(r["prediction"], r["joints"]): float(r["1500 ms"]) for r in csv.DictReader(f)}


def test_live_lockstep_evaluation_of_a_shipped_bag(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(120 + os.getpid() % 80))
    exe = Path(sys.executable).parent / "evaluate"
    name = "p4_table_and_shelves"
    proc = subprocess.run([str(exe), str(BAGS / name), "--live", "--stride", "4", "--out", str(tmp_path)],
                          env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / f"{name}_live_summary.json").read_text())
    # Every tick got its answer, nearly always computed on the newest sample sent.
    assert summary["ticks"] > 1000 and summary["unanswered"] == 0, summary
    assert summary["stale"] <= 0.02 * summary["ticks"], summary
    # The nodes compute what the offline lock-step computes: unconditioned ticks exactly, the
    # rest up to the goal arriving one tick later through the topics.
    assert summary["compared"] > 250 and summary["identical"] >= 0.4 * summary["compared"], summary
    assert summary["median_max_difference"] < 1e-3, summary
    live = _rows(tmp_path / f"{name}_live.csv")
    assert abs(live[("ours, live nodes", "9 key joints (sum)")] - live[("ours, offline", "9 key joints (sum)")]) \
        < 0.1 * live[("ours, offline", "9 key joints (sum)")], live
    # Through the live nodes, ours beats VRED 1.5 s ahead of each contact (the Table III protocol).
    before = _rows(tmp_path / f"{name}_live_before_contact.csv")
    for part in ("9 key joints (sum)", "right wrist"):
        assert before[("ours, live nodes", part)] < before[("VRED", part)], (part, before)
    preds = [m for _, _, m in read_bag_messages(tmp_path / f"{name}_live_predictions")]
    assert len(preds) == summary["predictions"]
    assert all(len(m.points) == 30 and len(m.joint_names) == 66 for m in preds[:50])
