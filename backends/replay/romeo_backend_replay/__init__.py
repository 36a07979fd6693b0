"""romeo_sdk backend plugin placeholder: registered so the plugin mechanism is exercised."""
