# Diverse expert data for a driver that must drive towns it has never seen: Navigate's random
# routes (every command: follow, left, straight, right) over procedural towns of the train split,
# traffic densities cycled over the towns and their episodes (every town drives each density,
# so any subset of towns holds them all), a new time of day, fog and rain each episode
# (Navigate's weather randomization, which never draws the test suite's night or dense fog),
# traffic lights, walkers and lane-changing traffic on.
#   drivesim-render dataset navigate_diverse --out data/navigate_diverse --workers 2
# Scale it with random_towns=N (and random_towns_offset=K for a disjoint chunk of the split).
tasks: [DriveSim-Navigate-v0]
towns: []
random_towns: 64
traffic_densities: [1.0, 2.0, 3.0, 4.0]
density_cycle: episodes
starts: [random]
seeds: [0, 1, 2, 3]
max_episode_steps: 2000
env_kwargs:
  route_length: [150.0, 400.0]
sensors:
  state: {route: target}  # the target point and the command: a command-only model selects its columns
