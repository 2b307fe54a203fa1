"""drivesim-experiment: grids of variants × training seeds × evaluation cells, their runs and statistics."""
