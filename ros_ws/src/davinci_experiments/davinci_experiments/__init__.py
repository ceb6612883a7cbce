"""davinci_experiments package."""
