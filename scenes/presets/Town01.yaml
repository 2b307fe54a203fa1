# A grid of two-lane roads (one lane each way) with X- and T-junctions.
name: Town01
topology: grid
blocks: [4, 3]
block_size: 90.0
lanes_per_direction: 1
removed_roads: 3
speed_limit_kmh: 40.0
building_height: [6.0, 24.0]
seed: 1
