"""Plain-text renderings of result summaries for the terminal."""
