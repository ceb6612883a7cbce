"""davinci_dynamics package."""
