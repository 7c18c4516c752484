"""CLI command groups; each module defines typer commands registered by swarmcap.cli."""
