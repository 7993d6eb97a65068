"""Damage tolerance of a cracked carrier: load cycles from the gear model, crack growth from the
carrier finite-element analysis, and the probability that a monitor detects the crack before it
is critical (docs/damage_tolerance.md)."""
