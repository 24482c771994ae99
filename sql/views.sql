-- DuckDB views over the warehouse's Parquet partitions.
-- {files} is replaced by the list of the table's partition files (quoted literals),
-- listed rather than globbed because a warehouse path may hold glob characters;
-- a view is created only for tables that have at least one city partition.
-- Every table carries `city`, so the partition folder names are not needed.

CREATE OR REPLACE VIEW {table} AS
SELECT * FROM read_parquet({files}, union_by_name = true);
