"""BC refuses DAgger data another model variant's policy drove (each variant its own states)."""
import json

import yaml

from tests.policies.helpers import COMMAND_LAYOUT, synthetic_episode
from tests.rl.helpers import TINY_FUSION

FUSION = "policy.fusion_overrides=" + json.dumps(TINY_FUSION)
RGB_ONLY = "policy.fusion_overrides=" + json.dumps({**TINY_FUSION, "modalities": ["rgb"], "fusion": "baseline"})


def _dataset(root, driver=None):
    import numpy as np

    from drivesim.dataset import write_episode

    (root / "episodes").mkdir(parents=True)
    sensors = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
               "lidar": {"num_points": 128}, "state": {"route": "command"}}
    (root / "dataset.yaml").write_text(yaml.safe_dump({"sensors": sensors, "driver": {"policy": driver or ""}}))
    rng = np.random.default_rng(0)
    for i in range(2):
        ep = synthetic_episode(rng, 24)
        ep["labels"]["target_speed"] = rng.uniform(0, 8, 24).astype(np.float32)
        ep["obs"]["state"] = np.tile(np.arange(8, dtype=np.float32), (24, 1))
        meta = {"task": "DriveSim-LaneKeep-v0", "town": "Town01", "start": 1, "seed": i, "steps": 24,
                "state_layout": COMMAND_LAYOUT, "weather": None}
        write_episode(root / "episodes" / f"ep{i}.h5", ep["obs"], ep["arrays"], ep["labels"], meta)
    return root


def _bc(data, out, variant, *extra):
    from drivesim.cli.pretrain_driving import main

    return main(["--data", *map(str, data), "--out", str(out), "max_updates=2", "val_fraction=0",
                 "policy.latent_dim=16", variant, *extra])


def test_dagger_data_of_another_variant_is_refused_and_of_its_own_accepted(tmp_path, capsys):
    expert = _dataset(tmp_path / "expert")
    assert _bc([expert], tmp_path / "bc0_fusion", FUSION) == 0
    dagger = _dataset(tmp_path / "dagger", driver=str(tmp_path / "bc0_fusion" / "bc.pt"))
    capsys.readouterr()
    assert _bc([expert, dagger], tmp_path / "bc_rgb", RGB_ONLY) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "dagger holds DAgger data driven by" in err and "another model variant" in err
    assert not (tmp_path / "bc_rgb" / "bc.pt").exists()
    assert _bc([expert, dagger], tmp_path / "bc_fusion", FUSION) == 0  # its own variant's states
    assert _bc([expert, dagger], tmp_path / "bc_rgb_anyway", RGB_ONLY, "allow_other_driver=true") == 0


def test_dagger_data_whose_driver_is_gone_is_refused(tmp_path, capsys):
    dagger = _dataset(tmp_path / "dagger", driver=str(tmp_path / "nowhere" / "bc.pt"))
    assert _bc([dagger], tmp_path / "bc", FUSION) == 2
    assert "which is gone" in capsys.readouterr().err


def test_dagger_data_driven_by_the_speed_law_is_refused_for_an_actor_pedal_model(tmp_path, capsys):
    """The same fusion model with its pedal from the target-speed head drives other states."""
    law = ("pedal=target_speed", "aux_labels=[target_speed]")
    expert = _dataset(tmp_path / "expert")
    assert _bc([expert], tmp_path / "bc0_law", FUSION, *law) == 0
    dagger = _dataset(tmp_path / "dagger", driver=str(tmp_path / "bc0_law" / "bc.pt"))
    capsys.readouterr()
    assert _bc([expert, dagger], tmp_path / "bc_actor", FUSION) == 2
    assert "another model variant" in capsys.readouterr().err
    assert _bc([expert, dagger], tmp_path / "bc_law", FUSION, *law) == 0


def test_a_follow_branch_kept_from_the_target_is_another_variant():
    from policies.pretrain.dagger_check import variant

    assert variant({"fusion": "cpu"}) == variant({"fusion": "cpu", "follow_target": True})
    assert variant({"fusion": "cpu", "follow_target": False}) != variant({"fusion": "cpu"})
