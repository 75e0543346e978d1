"""Synthetic Replica-like worlds: primitive furniture, a camera path, RGB-D + instance rendering."""
