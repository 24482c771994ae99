"""The warehouse: Parquet partitions, DuckDB views, snapshots, locks."""
