# Norisring (Nuremberg, Germany; DTM street circuit): a real, published centreline nobody on the team drew.
name: norisring
format: xy_csv
file: Norisring.csv
closed: true
source: >-
  TUMFTM/racetrack-database (https://github.com/TUMFTM/racetrack-database), file tracks/Norisring.csv
  copied unmodified from commit e59595d1f3573b30d1ded6a08984935b957688e0 (file last changed in
  17644277671b3200894732fa19a2d2e91919f42d, 2020-05-06). Per its README the centre line was fetched as
  GPS points from OpenStreetMap and smoothed by TUM's Chair of Automotive Technology; columns
  x_m, y_m, w_tr_right_m, w_tr_left_m (track widths, ignored here). Point order as published.
licence: >-
  LGPL-3.0 (the licence of the TUMFTM repository, its LICENSE file copied verbatim beside the data as
  LICENSE, with the GPL-3.0 text it supplements as COPYING). The underlying geometry derives from
  OpenStreetMap data, (c) OpenStreetMap contributors (ODbL 1.0).
description: >-
  Street circuit, about 2.3 km, 460 points every ~5 m; two hairpins (centreline R ~ 8.5-9 m) joined
  by long straights. Much faster than an FSAE course: useful as an open-licence real-world geometry and
  for testing the builders on real data, not for FSAE lap times.
ds_m: 0.5
smooth_window_m: 0.0
position_noise_m: 0.0
