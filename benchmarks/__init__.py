"""Benchmarks: tools that drive the services' own code and print figures (`liftnav bench ...`)."""
