"""davinci_trajectory package."""
