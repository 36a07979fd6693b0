"""Core implementations of the part interfaces, with the safety layer built in."""
