"""PyBullet backend for romeo_sdk: ROMEO, fixed-base, in front of a latched parametric door."""
