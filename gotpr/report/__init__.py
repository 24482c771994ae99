"""Tables and pictures for Dagster metadata and reports."""
