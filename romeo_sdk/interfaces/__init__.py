"""Small, typed interfaces that hide which robot is behind them."""

from romeo_sdk.interfaces.arm import ArmChain, VelocityCommand
from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame, RGBDSensor
from romeo_sdk.interfaces.clock import Clock
from romeo_sdk.interfaces.gripper import Gripper
from romeo_sdk.interfaces.ground_truth import GroundTruth
from romeo_sdk.interfaces.head import Head
from romeo_sdk.interfaces.joints import JointLimits, JointState

__all__ = [
    "ArmChain",
    "CameraIntrinsics",
    "Clock",
    "Gripper",
    "GroundTruth",
    "Head",
    "JointLimits",
    "JointState",
    "RGBDFrame",
    "RGBDSensor",
    "VelocityCommand",
]
