-- Cells where a parking lies north of a school (edit the labels and relation).
-- Edges read "src is <relation> of dst"; the reverse edge is implied, so both
-- orientations are checked.
SELECT DISTINCT e.city, e.cell_id, c.lat, c.lon
FROM scene_edges e
JOIN scene_nodes a ON a.city = e.city AND a.cell_id = e.cell_id AND a.node_id = e.src
JOIN scene_nodes b ON b.city = e.city AND b.cell_id = e.cell_id AND b.node_id = e.dst
JOIN cells c ON c.city = e.city AND c.cell_id = e.cell_id
WHERE (a.label = 'parking' AND b.label = 'school' AND e.relation = 'north')
   OR (a.label = 'school' AND b.label = 'parking' AND e.relation = 'south')
ORDER BY e.city, e.cell_id;
