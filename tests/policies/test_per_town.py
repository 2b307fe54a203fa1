"""``drivesim-pretrain --per-town K``: the K lowest seeds of each town, across the --data folders
(the nested subsets of a generalisation curve's towns-count points)."""
import pytest
import yaml

from policies.pretrain.driving import first_per_town, select_episodes
from tests.policies.helpers import synthetic_folder
from tests.rl.helpers import TINY_FUSION


@pytest.fixture(scope="module")
def two_folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("per_town")
    one = synthetic_folder(root / "one", [("random:0", s) for s in (3, 0, 2, 1)])
    other = synthetic_folder(root / "other", [("random:1", 1), ("random:1", 0), ("random:2", 5)])
    return one, other


def _keys(paths):
    from drivesim.dataset import read_meta

    return sorted((read_meta(p)["town"], read_meta(p)["seed"]) for p in paths)


def test_the_lowest_seeds_of_each_town_are_kept_across_folders(two_folders):
    paths = [p for root in two_folders for p in select_episodes(root)]
    assert _keys(first_per_town(paths, 2)) == [("random:0", 0), ("random:0", 1), ("random:1", 0), ("random:1", 1),
                                               ("random:2", 5)]
    assert _keys(first_per_town(paths, 1)) == [("random:0", 0), ("random:1", 0), ("random:2", 5)]
    assert set(first_per_town(paths, 1)) <= set(first_per_town(paths, 2))  # nested
    with pytest.raises(ValueError, match="--per-town: must be >= 1"):
        first_per_town(paths, 0)


def test_pretrain_trains_on_the_subset_and_records_it(two_folders, tmp_path, capsys):
    from drivesim.cli.pretrain_driving import main

    one, other = two_folders
    fusion = f"policy.fusion_overrides={TINY_FUSION}".replace("'", '"')
    out = tmp_path / "bc"
    assert main(["--data", str(one), str(other), "--per-town", "1", "--out", str(out), "max_updates=2",
                 "val_fraction=0", fusion, "policy.latent_dim=16"]) == 0
    run = yaml.safe_load((out / "pretrain.yaml").read_text())
    assert run["per_town"] == 1 and _keys(run["train_episodes"]) == [("random:0", 0), ("random:1", 0), ("random:2", 5)]
    capsys.readouterr()
    assert main(["--data", str(one), "--per-town", "0", "--out", str(tmp_path / "bad"), "max_updates=1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "drivesim-pretrain: error: --per-town: must be >= 1, got 0"
