"""Resuming from a checkpoint (``observer/core/resume.py``): what the observer decides at
start, at its first detection and after each fused sample, the state its diagnostics show and
the lines it logs; a refused checkpoint gives the refusal reason."""

from __future__ import annotations

import math
from dataclasses import replace

from los_interfaces_py import scenario as scenarios
from los_observer.observer.core import checkpoint as checkpoints
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.observer import Observer
from los_observer.observer.core.resume import CheckpointResume, ResumeState

ORIGIN = 1_000_000_000
S = 1_000_000_000
MAX_AGE = 5 * S


def config() -> ObserverConfig:
    return ObserverConfig.from_scenario(scenarios.load("6.4").with_default_estimator())


def written(tmp_path, cfg: ObserverConfig, stamp: int = ORIGIN + 10 * S):
    """A checkpoint file of a fresh observer of ``cfg`` after the sample at ``stamp``."""
    path = tmp_path / "observer_checkpoint.npz"
    resume = CheckpointResume(path, MAX_AGE)
    assert resume.write(Observer(cfg, with_centralised=False), ORIGIN, stamp) is None
    return path


def test_no_checkpoint_file_is_no_resume_and_no_message(tmp_path):
    for path in (None, tmp_path / "absent.npz"):
        resume = CheckpointResume(path, MAX_AGE)
        assert resume.read() is None and resume.pending is None
        assert resume.start(Observer(config()), config(), ORIGIN, None) is None
        assert resume.state == ResumeState()
    values = ResumeState().values()
    assert values["resumed_from_checkpoint"] == "false" and values["checkpoint_refused"] == ""
    assert math.isnan(values["checkpoint_t"]) and math.isnan(values["checkpoint_age"])


def test_a_checkpoint_of_this_configuration_is_resumed_at_the_first_detection(tmp_path):
    cfg = config()
    path = written(tmp_path, cfg)
    resume = CheckpointResume(path, MAX_AGE)
    assert resume.read() is None and resume.pending is not None
    outcome = resume.start(Observer(cfg, with_centralised=False), cfg, ORIGIN + 11 * S, None)
    assert outcome.resumed and not outcome.discard_observer
    assert (outcome.origin_ns, outcome.stamp_ns) == (ORIGIN, ORIGIN + 10 * S)
    assert outcome.message.startswith(f"resumed the tracks of t = 10.000 s from {path} (1.000 s ")
    assert resume.state == ResumeState(True, 10.0, 1.0)
    assert resume.state.values() == {
        "resumed_from_checkpoint": "true",
        "checkpoint_t": 10.0,
        "checkpoint_age": 1.0,
        "checkpoint_refused": "",
    }
    assert resume.start(Observer(cfg), cfg, ORIGIN + 12 * S, ORIGIN) is None  # only once


def test_a_checkpoint_of_another_configuration_is_refused_with_the_reason(tmp_path):
    cfg = config()
    path = written(tmp_path, cfg)
    other = replace(cfg, robot_speed=cfg.robot_speed + 1.0)
    resume = CheckpointResume(path, MAX_AGE)
    resume.read()
    outcome = resume.start(Observer(other, with_centralised=False), other, ORIGIN + 11 * S, None)
    reason = "written by an observer of another configuration (scenario, sensors, estimator)"
    assert not outcome.resumed and not outcome.discard_observer and outcome.origin_ns is None
    assert outcome.message == f"not resuming from {path}: {reason}; tracks start again"
    assert resume.state == ResumeState(refused=reason)
    assert resume.state.values()["resumed_from_checkpoint"] == "false"


def test_a_too_old_checkpoint_is_refused(tmp_path):
    cfg = config()
    resume = CheckpointResume(written(tmp_path, cfg), MAX_AGE)
    resume.read()
    outcome = resume.start(Observer(cfg), cfg, ORIGIN + 16 * S, None)
    assert not outcome.resumed and "more than 5 s" in resume.state.refused


def test_a_file_that_is_no_checkpoint_is_refused_at_start(tmp_path):
    path = tmp_path / "observer_checkpoint.npz"
    path.write_bytes(b"not a checkpoint")
    resume = CheckpointResume(path, MAX_AGE)
    message = resume.read()
    assert message is not None and message.startswith(f"not resuming: {path}: ")
    assert resume.pending is None and resume.state.refused == message[len("not resuming: ") :]
    assert resume.start(Observer(config()), config(), ORIGIN, None) is None


def test_a_restore_that_fails_half_way_asks_for_new_filters(tmp_path):
    cfg = config()
    resume = CheckpointResume(tmp_path / "unused.npz", MAX_AGE)
    resume.pending = checkpoints.Checkpoint(checkpoints.fingerprint(cfg), ORIGIN, ORIGIN, {})
    outcome = resume.start(Observer(cfg), cfg, ORIGIN + S, None)
    assert not outcome.resumed and outcome.discard_observer
    assert "missing or of another shape" in resume.state.refused


def test_writing_needs_a_path_and_a_time_origin_and_reports_an_error(tmp_path):
    observer = Observer(config(), with_centralised=False)
    assert CheckpointResume(None, MAX_AGE).write(observer, ORIGIN, ORIGIN) is None
    path = tmp_path / "observer_checkpoint.npz"
    assert CheckpointResume(path, MAX_AGE).write(observer, None, ORIGIN) is None
    assert not path.exists()
    missing = tmp_path / "no such folder" / "observer_checkpoint.npz"
    message = CheckpointResume(missing, MAX_AGE).write(observer, ORIGIN, ORIGIN)
    assert message is not None and message.startswith("checkpoint not written: ")
    assert checkpoints.read(written(tmp_path, config())).stamp_ns == ORIGIN + 10 * S
