"""Means of trained models, written as one checkpoint (``train heads --average``, ``train path
--average``): a checkpoint of the models' kind whose config is ``{"members": [config, ...]}``,
which the registry (``build_model``) rebuilds as the kind's ``ensemble.Ensemble`` module.
"""

from __future__ import annotations

from pathlib import Path

from . import build_model
from .checkpoint import load_checkpoint, save_checkpoint


def average_checkpoints(paths: list[Path], out: Path, kind: str, what: str, log=print) -> Path:
    """One checkpoint of ``kind`` holding the mean of the trained models in ``paths``, written to
    ``out`` (a file, or a folder that gets the first one's file name). An ensemble among
    ``paths`` is taken apart: each of its members counts as one model (so a mean of two and one
    more model make a mean of three). ``what`` names the models in messages ("path models")."""
    members, states, sources, best = [], [], [], []
    for p in paths:
        c = load_checkpoint(p, kind)
        if "members" in c["config"]:
            n = len(c["config"]["members"])
            sources += c.get("averaged") or [f"{p} member {i}" for i in range(n)]
            best += c.get("best_val") or [None] * n
            ensemble = build_model(kind, c["config"])
            ensemble.load_state_dict(c["state_dict"])
            members += c["config"]["members"]
            states += [m.state_dict() for m in ensemble.members]
        else:
            members.append(c["config"])
            states.append(c["state_dict"])
            sources.append(str(p))
            best.append(c.get("best_val"))
    if len(members) < 2:
        raise ValueError(f"average at least two {what}, not {len(members)}")
    model = build_model(kind, {"members": members})
    for member, state in zip(model.members, states):
        member.load_state_dict(state)
    out = Path(out)
    path = out / Path(paths[0]).name if out.is_dir() or not out.suffix else out
    save_checkpoint(path, kind, {"members": members}, model.state_dict(), averaged=sources, best_val=best)
    log(f"{path}: the mean of {len(members)} {what} ({', '.join(sources)})")
    return path
