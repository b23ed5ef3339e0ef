"""The command-line interface (typer + rich): thin commands over the library."""
