# A loop road around a small town centre, joined by four spokes (T-junctions on the loop).
name: Town04
topology: loop
blocks: [2, 2]
block_size: 80.0
loop_margin: 70.0
lanes_per_direction: 1
speed_limit_kmh: 50.0
building_height: [6.0, 20.0]
tree_spacing: 14.0
seed: 4
