import pytest

from scenes import TownSpec, load_town, resolve_spec


def test_defaults_are_valid_and_round_trip(tmp_path):
    spec = TownSpec(name="t", blocks=(2, 2), seed=7)
    path = tmp_path / "t.yaml"
    import yaml

    path.write_text(yaml.safe_dump(spec.to_dict()))
    assert TownSpec.from_yaml(path) == spec
    assert resolve_spec(str(path)) == spec


@pytest.mark.parametrize("data, key", [
    ({"blokcs": [2, 2]}, "blokcs"),
    ({"lane_width": "wide"}, "lane_width"),
    ({"lane_width": 9.0}, "lane_width"),
    ({"lanes_per_direction": 1.5}, "lanes_per_direction"),
    ({"blocks": [2]}, "blocks"),
    ({"blocks": [0, 2]}, "blocks[0]"),
    ({"topology": "spiral"}, "topology"),
    ({"building_height": [30, 10]}, "building_height"),
    ({"seed": -1}, "seed"),
    ({"topology": "loop", "blocks": [3, 2]}, "blocks"),
])
def test_bad_values_name_the_key(data, key):
    with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")):
        TownSpec.from_dict(data)


def test_yaml_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nsidewalk_widht: 3\n")
    with pytest.raises(ValueError, match="bad.yaml.*sidewalk_widht"):
        TownSpec.from_yaml(path)


def test_unknown_town_names_are_rejected():
    with pytest.raises(ValueError, match="Town09"):
        load_town("Town09")
    with pytest.raises(ValueError, match="random:abc"):
        load_town("random:abc")


def test_too_small_blocks_for_wide_roads_are_rejected():
    from scenes import build_town

    with pytest.raises(ValueError, match="block_size"):
        build_town(TownSpec(blocks=(2, 2), block_size=30.0, lanes_per_direction=3, sidewalk_width=6.0))
