"""The `liftnav` command's subcommands, one module each (liftnav_tools/cli.py puts them together)."""
