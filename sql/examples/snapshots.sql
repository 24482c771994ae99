-- The snapshots of each city, newest first: when each was built, from which data
-- (content hash, the data's own timestamp) and the size of its tables.
SELECT s.city, s.snapshot_id, s.built_at, s.data_timestamp, left(s.content_hash, 19) AS hash,
       sum(s.rows) FILTER (WHERE s.table_name = 'cells') AS cells,
       sum(s.rows) FILTER (WHERE s.table_name = 'scene_nodes') AS nodes,
       sum(s.bytes) AS bytes
FROM snapshots s
GROUP BY ALL
ORDER BY s.city, s.built_at DESC;
