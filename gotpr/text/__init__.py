"""Text in: generated descriptions and the parser that turns text into scene graphs."""
