# Parquet already in canonical channel names (docs/data-schema.md).
name: canonical_parquet
description: Parquet with canonical column names
format: canonical_parquet
time: {source: time_s, unit: s}
