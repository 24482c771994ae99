-- Cells and mean nodes per cell by split, per city.
SELECT city, split, count(*) AS cells, round(avg(n_nodes), 1) AS mean_nodes
FROM cells
GROUP BY city, split
ORDER BY city, split;
