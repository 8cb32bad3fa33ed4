# One goal that never finishes: stopped from outside, its goal must be cancelled.
plan: hang
steps:
  - fibHang
