"""LiftNav planner service."""
