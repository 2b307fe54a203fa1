# Multi-lane avenues (two lanes each way) with curves.
name: Town03
topology: grid
blocks: [3, 2]
block_size: 120.0
lanes_per_direction: 2
curve_amplitude: 10.0
removed_roads: 0
speed_limit_kmh: 50.0
building_height: [10.0, 45.0]
seed: 3
