"""The `liftnav` command's subcommands, one module each (liftnav/cli.py puts them together)."""
