"""compare: run tables from images and simulations, the scaling-law collapse, figures, the CLI."""

__all__: list[str] = []
