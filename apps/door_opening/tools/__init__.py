"""Above the door app: its command lines, its evaluation and its scene set-up.

They may import the app and the SDK; the app never imports them, and the SDK
reaches them only through the app's plugin (``apps.door_opening.plugin``).
"""
