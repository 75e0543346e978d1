"""LiftNav detector service."""
