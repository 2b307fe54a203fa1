# drivesim benchmark suite dev@2: data, not code; see drivesim/evaluation/suite.py
name: dev
version: 2
purpose: dev
description: 'Model-selection suite: 12 validation-split random towns, training weathers.'
route_length_m: [200.0, 500.0]
max_episode_steps: 4000
traffic_seeds: [0, 1, 2]
weathers:
  clear_noon: {time_of_day_h: 12.0, fog_visibility_m: 0.0, rain: 0.0}
  wet_dusk: {time_of_day_h: 17.0, fog_visibility_m: 0.0, rain: 0.7}
  misty_morning: {time_of_day_h: 8.0, fog_visibility_m: 120.0, rain: 0.0}
held_out_weathers: []
routes:
- {id: dev-000, town: 'random:2000000', route_seed: 0, weather: clear_noon, traffic_density: 2.0, length_m: 322.8, start_xy: [-78.31, 151.97]}
- {id: dev-001, town: 'random:2000001', route_seed: 0, weather: wet_dusk, traffic_density: 3.0, length_m: 271.9, start_xy: [-91.54, -151.91]}
- {id: dev-002, town: 'random:2000002', route_seed: 0, weather: misty_morning, traffic_density: 4.0, length_m: 493.3, start_xy: [1.75, -26.89]}
- {id: dev-003, town: 'random:2000003', route_seed: 0, weather: clear_noon, traffic_density: 2.0, length_m: 424.6, start_xy: [1.75, -24.76]}
- {id: dev-004, town: 'random:2000004', route_seed: 0, weather: wet_dusk, traffic_density: 3.0, length_m: 343.2, start_xy: [5.82, -21.11]}
- {id: dev-005, town: 'random:2000005', route_seed: 0, weather: misty_morning, traffic_density: 4.0, length_m: 334.0, start_xy: [1.75, -27.95]}
- {id: dev-006, town: 'random:2000006', route_seed: 0, weather: clear_noon, traffic_density: 2.0, length_m: 292.1, start_xy: [-72.61, 92.34]}
- {id: dev-007, town: 'random:2000007', route_seed: 0, weather: wet_dusk, traffic_density: 3.0, length_m: 319.3, start_xy: [-24.27, 157.07]}
- {id: dev-008, town: 'random:2000008', route_seed: 0, weather: misty_morning, traffic_density: 4.0, length_m: 457.1, start_xy: [-23.26, 137.9]}
- {id: dev-009, town: 'random:2000009', route_seed: 0, weather: clear_noon, traffic_density: 2.0, length_m: 361.6, start_xy: [109.31, -0.49]}
- {id: dev-010, town: 'random:2000010', route_seed: 0, weather: wet_dusk, traffic_density: 3.0, length_m: 422.4, start_xy: [27.58, 103.45]}
- {id: dev-011, town: 'random:2000011', route_seed: 0, weather: misty_morning, traffic_density: 4.0, length_m: 200.9, start_xy: [23.89, 46.28]}
