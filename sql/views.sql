-- DuckDB views over the warehouse's Parquet partitions.
-- {parquet} is replaced by the warehouse's parquet folder; a view is created
-- only for tables that have at least one city partition.
-- Every table carries `city`, so the partition folder names are not needed.

CREATE OR REPLACE VIEW {table} AS
SELECT * FROM read_parquet('{parquet}/{table}/city=*/*.parquet', union_by_name = true);
