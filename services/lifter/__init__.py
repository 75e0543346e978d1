"""LiftNav lifter service."""
