"""davinci_control package."""
