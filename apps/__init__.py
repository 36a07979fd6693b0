"""Applications. They depend only on romeo_sdk's interfaces and never import a backend,
so the same app runs on simulation, replay and a real robot. The door app comes next."""
