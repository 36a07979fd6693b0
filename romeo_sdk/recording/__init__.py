"""Recording runs to MCAP with Foxglove's well-known schemas (protobuf), so files open in Foxglove as they are."""

from romeo_sdk.recording.recorder import Recorder, RecorderStats
from romeo_sdk.recording.tap import RecordingHardware

__all__ = ["Recorder", "RecorderStats", "RecordingHardware"]
