"""LiftNav navigator service: the owner of a goal from acceptance to its end."""
