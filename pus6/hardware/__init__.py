"""The robot's hardware as the controller meets it: sensing (encoders, pose and rate
estimation, delay) and actuation (force limit, current-loop lag, speed limiter, end stops,
rail friction)."""

from .actuation import Actuation
from .sensing import Encoders, PoseEstimator, Sensing, SensingParameters

__all__ = ["Actuation", "Encoders", "PoseEstimator", "Sensing", "SensingParameters"]
