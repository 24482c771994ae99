-- The ten most common node labels per city (generic tag labels and names alike).
SELECT city, label, count(*) AS n
FROM scene_nodes
GROUP BY city, label
QUALIFY row_number() OVER (PARTITION BY city ORDER BY count(*) DESC, label) <= 10
ORDER BY city, n DESC, label;
