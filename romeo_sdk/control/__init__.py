"""Control: the whole-body QP (PlaCo), loops on the backend clock, PBVS, and the safety layer.

Heavy imports (placo, pinocchio) happen when the controller is built, not here.
"""

from romeo_sdk.control.whole_body import ControlError, ControllerConfig, ControlResult, WholeBodyController

__all__ = ["ControlError", "ControlResult", "ControllerConfig", "WholeBodyController"]
