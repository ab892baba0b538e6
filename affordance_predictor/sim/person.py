"""The people of a generated dataset: body size, gait and movement style."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class PersonParams:
    """How one person moves. Ranges follow ../shared/HUMAN_MOTION_FACTS.md."""

    index: int
    height_m: float            # adult standing height, 1.55-1.95 m
    walk_speed_mps: float      # preferred indoor speed, 0.95-1.3 m/s
    cadence_spm: float         # steps per minute, 100-120
    arm_swing_rad: float       # shoulder flexion amplitude while walking (~15 deg = 30 deg range)
    reach_time_s: float        # base duration of a reach, 0.55-0.9 s (scaled by distance)
    lean_preference: float     # > 1 leans the trunk more, < 1 uses the arm more
    stand_distance_m: float    # pelvis distance from a surface edge when reaching, 0.22-0.32 m
    hesitation_s: float        # mean pause between actions
    seed: int

    def to_dict(self) -> dict:
        return asdict(self)


def sample_people(n: int, seed: int) -> list[PersonParams]:
    """n different people, deterministic from the seed; heights spread over 1.55-1.95 m."""
    rng = np.random.default_rng(seed)
    # Spread heights (stratified), then shuffle so train/test people are not sorted by height.
    heights = 1.55 + (np.arange(n) + rng.uniform(0.2, 0.8, n)) / n * 0.40
    rng.shuffle(heights)
    people = []
    for i in range(n):
        h = float(heights[i])
        people.append(PersonParams(
            index=i + 1,
            height_m=round(h, 3),
            walk_speed_mps=float(rng.uniform(0.95, 1.3)),
            cadence_spm=float(np.clip(100 + (h - 1.55) * -15 + rng.uniform(2, 18), 100, 120)),
            arm_swing_rad=float(np.radians(rng.uniform(10, 18))),
            reach_time_s=float(rng.uniform(0.55, 0.9)),
            lean_preference=float(rng.uniform(0.7, 1.4)),
            stand_distance_m=float(rng.uniform(0.22, 0.32)),
            hesitation_s=float(rng.uniform(0.05, 0.3)),
            seed=int(rng.integers(0, 2**31 - 1)),
        ))
    return people
