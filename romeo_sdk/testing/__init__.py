"""What a backend must pass, for any backend to run: ``romeo_sdk.testing.contract``."""
