# A smaller, denser grid of two-lane roads.
name: Town02
topology: grid
blocks: [3, 2]
block_size: 70.0
lanes_per_direction: 1
removed_roads: 1
speed_limit_kmh: 30.0
building_height: [5.0, 15.0]
parked_car_density: 0.25
seed: 2
