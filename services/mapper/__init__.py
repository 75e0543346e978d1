"""LiftNav mapper service."""
