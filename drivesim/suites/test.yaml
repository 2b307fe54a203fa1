# drivesim benchmark suite test@2: data, not code; see drivesim/evaluation/suite.py
name: test
version: 2
purpose: test
description: 'Held-out driving benchmark: Town01-04 and 20 test-split random towns, lights, walkers, lane-changing traffic;
  night and dense fog never appear in training data. Read only to report results.'
route_length_m: [200.0, 500.0]
max_episode_steps: 4000
traffic_seeds: [0, 1, 2]
weathers:
  clear_noon: {time_of_day_h: 12.0, fog_visibility_m: 0.0, rain: 0.0}
  wet_dusk: {time_of_day_h: 17.0, fog_visibility_m: 0.0, rain: 0.7}
  night: {time_of_day_h: 23.0, fog_visibility_m: 0.0, rain: 0.0}
  dense_fog: {time_of_day_h: 10.0, fog_visibility_m: 18.0, rain: 0.0}
held_out_weathers: [night, dense_fog]
routes:
- {id: test-000, town: Town01, route_seed: 0, weather: clear_noon, traffic_density: 2.0, length_m: 359.4, start_xy: [112.81, 46.75]}
- {id: test-001, town: Town01, route_seed: 1, weather: wet_dusk, traffic_density: 3.0, length_m: 280.4, start_xy: [-88.25, 99.81]}
- {id: test-002, town: Town02, route_seed: 0, weather: night, traffic_density: 4.0, length_m: 424.8, start_xy: [-85.1, 71.75]}
- {id: test-003, town: Town02, route_seed: 1, weather: dense_fog, traffic_density: 2.0, length_m: 214.9, start_xy: [-36.75, 28.33]}
- {id: test-004, town: Town03, route_seed: 0, weather: clear_noon, traffic_density: 3.0, length_m: 496.7, start_xy: [-89.43, 125.18]}
- {id: test-005, town: Town03, route_seed: 1, weather: wet_dusk, traffic_density: 4.0, length_m: 278.4, start_xy: [-71.1, 46.16]}
- {id: test-006, town: Town04, route_seed: 0, weather: night, traffic_density: 2.0, length_m: 327.6, start_xy: [1.75, -21.35]}
- {id: test-007, town: Town04, route_seed: 1, weather: dense_fog, traffic_density: 3.0, length_m: 386.3, start_xy: [-145.33, 95.08]}
- {id: test-008, town: 'random:1000000', route_seed: 0, weather: clear_noon, traffic_density: 4.0, length_m: 496.5, start_xy: [63.52, 41.1]}
- {id: test-009, town: 'random:1000001', route_seed: 0, weather: wet_dusk, traffic_density: 2.0, length_m: 407.2, start_xy: [21.44, 39.48]}
- {id: test-010, town: 'random:1000002', route_seed: 0, weather: night, traffic_density: 3.0, length_m: 315.7, start_xy: [-24.76, 153.35]}
- {id: test-011, town: 'random:1000003', route_seed: 0, weather: dense_fog, traffic_density: 4.0, length_m: 227.6, start_xy: [-110.95, -190.32]}
- {id: test-012, town: 'random:1000004', route_seed: 0, weather: clear_noon, traffic_density: 2.0, length_m: 232.8, start_xy: [-117.23, -193.24]}
- {id: test-013, town: 'random:1000005', route_seed: 0, weather: wet_dusk, traffic_density: 3.0, length_m: 448.2, start_xy: [159.72, -5.25]}
- {id: test-014, town: 'random:1000006', route_seed: 0, weather: night, traffic_density: 4.0, length_m: 437.6, start_xy: [-53.11, 71.15]}
- {id: test-015, town: 'random:1000007', route_seed: 0, weather: dense_fog, traffic_density: 2.0, length_m: 311.7, start_xy: [-126.21, 99.95]}
- {id: test-016, town: 'random:1000008', route_seed: 0, weather: clear_noon, traffic_density: 3.0, length_m: 423.3, start_xy: [25.34, -2.28]}
- {id: test-017, town: 'random:1000009', route_seed: 0, weather: wet_dusk, traffic_density: 4.0, length_m: 296.5, start_xy: [-20.84, 74.75]}
- {id: test-018, town: 'random:1000010', route_seed: 0, weather: night, traffic_density: 2.0, length_m: 221.0, start_xy: [125.84, -2.69]}
- {id: test-019, town: 'random:1000011', route_seed: 0, weather: dense_fog, traffic_density: 3.0, length_m: 366.6, start_xy: [-66.94, 93.03]}
- {id: test-020, town: 'random:1000012', route_seed: 0, weather: clear_noon, traffic_density: 4.0, length_m: 260.4, start_xy: [105.73, 45.4]}
- {id: test-021, town: 'random:1000013', route_seed: 0, weather: wet_dusk, traffic_density: 2.0, length_m: 398.9, start_xy: [23.46, 55.32]}
- {id: test-022, town: 'random:1000014', route_seed: 0, weather: night, traffic_density: 3.0, length_m: 278.8, start_xy: [-23.24, 137.75]}
- {id: test-023, town: 'random:1000015', route_seed: 0, weather: dense_fog, traffic_density: 4.0, length_m: 240.1, start_xy: [90.95, 47.97]}
- {id: test-024, town: 'random:1000016', route_seed: 0, weather: clear_noon, traffic_density: 2.0, length_m: 281.5, start_xy: [-55.03, 68.45]}
- {id: test-025, town: 'random:1000017', route_seed: 0, weather: wet_dusk, traffic_density: 3.0, length_m: 250.8, start_xy: [-121.75, -210.35]}
- {id: test-026, town: 'random:1000018', route_seed: 0, weather: night, traffic_density: 4.0, length_m: 314.8, start_xy: [1.75, -20.9]}
- {id: test-027, town: 'random:1000019', route_seed: 0, weather: dense_fog, traffic_density: 2.0, length_m: 456.3, start_xy: [-67.88, 92.55]}
