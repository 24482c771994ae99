"""City partitions: one static partition per configured city."""


import dagster as dg

from gotpr.cities import load_cities

city_partitions = dg.StaticPartitionsDefinition(sorted(load_cities()))
