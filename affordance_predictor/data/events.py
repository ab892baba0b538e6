"""Grasp and place events from a segmentation, and the person split."""

from __future__ import annotations

from dataclasses import dataclass

NULL_LABELS = {"null", "none", ""}


@dataclass(frozen=True)
class Event:
    kind: str        # "grasp" or "place"
    frame: int       # contact frame
    obj: str         # rigid-body name
    segment: tuple[int, int]  # the carry segment (grasp frame, place frame)


def events_from_segments(segments: list[tuple[int, int, str]]) -> list[Event]:
    """A carry segment (start, end, object) is a grasp at its start and a place at its end."""
    events = []
    for start, end, label in segments:
        if label.strip().lower() in NULL_LABELS:
            continue
        events.append(Event("grasp", int(start), label, (int(start), int(end))))
        events.append(Event("place", int(end), label, (int(start), int(end))))
    events.sort(key=lambda e: e.frame)
    return events


def split_people(people: list[int], n_train: int = 3) -> tuple[list[int], list[int]]:
    """The paper's split by person: the first ``n_train`` for training, the rest for testing."""
    people = sorted(people)
    if len(people) < 2:
        raise ValueError(f"need at least two people to split, got {people}")
    n_train = min(n_train, len(people) - 1)
    return people[:n_train], people[n_train:]
