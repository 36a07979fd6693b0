"""What the door app's phases do again and again: arms, hand, moves, the held lever, the plan, the panel,
the way to rest, the door's angle, and pressing a door shut. Functions of the ``DoorContext``."""
