"""Expert datasets: noise-injected expert episodes recorded with the env's sensors and labels,
stored as one HDF5 shard per episode, with a dataset card."""
from drivesim.dataset.card import dataset_summary, write_card
from drivesim.dataset.collect import DATASET_SENSORS, DatasetConfig, collect, dataset_config, episode_name
from drivesim.dataset.labels import LABELS, step_labels
from drivesim.dataset.noise import BurstNoise, NoiseConfig
from drivesim.dataset.shards import (ShardError, list_episodes, read_episode, read_meta, select_state,
                                     write_episode)

__all__ = ["DATASET_SENSORS", "LABELS", "BurstNoise", "DatasetConfig", "NoiseConfig", "ShardError", "collect",
           "dataset_config", "dataset_summary", "episode_name", "list_episodes", "read_episode", "read_meta",
           "select_state", "step_labels", "write_card", "write_episode"]
