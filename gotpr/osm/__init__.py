"""OpenStreetMap in: local extracts, Overpass, one entry point per city."""
