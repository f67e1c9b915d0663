"""Former home of the replay, kept only as an alias for callers not yet moved
(tests/ros/test_recorder_replay.py): the replay is :mod:`nip_twin.replay`."""

from .replay import replay_recording as replay_against_twin  # noqa: F401

__all__ = ["replay_against_twin"]
