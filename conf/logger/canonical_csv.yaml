# CSV already in canonical channel names (docs/data-schema.md); units are those the names carry.
name: canonical_csv
description: CSV with a header row of canonical channel names (e.g. a dyno DAQ export)
format: canonical_csv
time: {source: time_s, unit: s}
