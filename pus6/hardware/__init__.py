"""The robot's hardware as the controller meets it: sensing (encoders, pose and rate
estimation, delay) and actuation."""

from .sensing import Encoders, PoseEstimator, Sensing, SensingParameters

__all__ = ["Encoders", "PoseEstimator", "Sensing", "SensingParameters"]
