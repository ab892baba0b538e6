"""Datasets: MoGaze-format sessions, grasp/place events and training windows."""

from .mogaze import DatasetError, RecordedSession, find_sessions, load_session, write_session

__all__ = ["DatasetError", "RecordedSession", "find_sessions", "load_session", "write_session"]
