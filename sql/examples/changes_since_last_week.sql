-- What changed in each city since last week: cells added or removed, and scene
-- nodes whose label changed, between the snapshot current a week ago and now.
-- The baseline is the newest kept snapshot built at least 7 days ago, or the
-- oldest kept one when the history is younger than a week. Cells are matched by
-- their grid point and nodes by (grid point, OSM element), because cell ids are
-- renumbered by every build.
WITH kept AS (
    SELECT DISTINCT h.city, h.snapshot_id, s.built_at
    FROM cells_history h
    JOIN (SELECT DISTINCT city, snapshot_id, built_at FROM snapshots) s USING (city, snapshot_id)
),
baseline AS (
    SELECT city, coalesce(
               max(snapshot_id) FILTER (WHERE built_at <= now() - INTERVAL 7 DAY),
               min(snapshot_id)) AS snapshot_id
    FROM kept
    GROUP BY city
),
old_cells AS (SELECT c.* FROM cells_history c JOIN baseline USING (city, snapshot_id)),
old_nodes AS (SELECT n.* FROM scene_nodes_history n JOIN baseline USING (city, snapshot_id)),
new_cells AS (SELECT * FROM cells WHERE city IN (SELECT city FROM baseline)),
cell_changes AS (
    SELECT coalesce(n.city, o.city) AS city,
           CASE WHEN o.cell_id IS NULL THEN 'cell added' ELSE 'cell removed' END AS change,
           coalesce(n.lat, o.lat) AS lat,
           coalesce(n.lon, o.lon) AS lon,
           coalesce(n.cell_id, o.cell_id) AS cell_id,
           NULL::VARCHAR AS element,
           NULL::VARCHAR AS old_label,
           NULL::VARCHAR AS new_label
    FROM new_cells n
    FULL JOIN old_cells o ON n.city = o.city AND n.lat = o.lat AND n.lon = o.lon
    WHERE n.cell_id IS NULL OR o.cell_id IS NULL
),
label_changes AS (
    SELECT n.city, 'label changed' AS change, nc.lat, nc.lon, nc.cell_id,
           n.osm_type || '/' || n.osm_id AS element, o.label AS old_label, n.label AS new_label
    FROM scene_nodes n
    JOIN new_cells nc ON nc.city = n.city AND nc.cell_id = n.cell_id
    JOIN old_cells oc ON oc.city = nc.city AND oc.lat = nc.lat AND oc.lon = nc.lon
    JOIN old_nodes o ON o.city = oc.city AND o.cell_id = oc.cell_id
                    AND o.osm_type = n.osm_type AND o.osm_id = n.osm_id
    WHERE o.label <> n.label
)
SELECT b.snapshot_id AS since, c.*
FROM (SELECT * FROM cell_changes UNION ALL SELECT * FROM label_changes) c
JOIN baseline b USING (city)
ORDER BY city, change, lat, lon, element;
