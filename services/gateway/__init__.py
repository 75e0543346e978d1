"""LiftNav gateway service."""
