-- Scene nodes by what they are, not only by their label: every name and kind of an
-- element (class values, building type, cuisine, religion, sport, brand, operator)
-- lives in scene_node_terms. Here: the cells holding a place of worship, with its name.
SELECT n.city, n.cell_id, n.label, list(DISTINCT t.term ORDER BY t.term) AS terms,
       round(min(n.dist_m), 1) AS dist_m
FROM scene_nodes AS n
JOIN scene_node_terms AS t USING (city, osm_type, osm_id)
WHERE n.osm_id IN (SELECT osm_id FROM scene_node_terms
                   WHERE term IN ('place of worship', 'church', 'mosque', 'synagogue'))
GROUP BY ALL
ORDER BY n.city, dist_m, n.cell_id
LIMIT 20;
