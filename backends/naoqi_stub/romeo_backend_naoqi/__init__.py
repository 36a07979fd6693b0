"""The NAOqi stub robot (``romeo naoqi-stub``) and the ``naoqi://`` backend that drives it or a real robot."""


def quiet_qi() -> None:
    """libqi logs every service registration and a path warning at INFO/WARNING; errors still show."""
    import qi.logging

    qi.logging.setLevel(qi.logging.ERROR)
