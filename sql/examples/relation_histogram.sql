-- How often each relation occurs, per city, with its share of the city's edges.
SELECT city, relation, count(*) AS n,
       round(count(*) / sum(count(*)) OVER (PARTITION BY city), 3) AS share
FROM scene_edges
GROUP BY city, relation
ORDER BY city, relation;
