"""Evaluation harnesses: they build scenes in a simulator and judge results against its
ground truth. Nothing here may be imported by perception, control or apps."""
