"""How far LiftNav trusts a depth reading: the mapper fuses depth up to DEPTH_MAX_M by default
(MAPPER_DEPTH_MAX_M), and the tools that size a map for a recording reach as far."""

DEPTH_MAX_M = 6.0
