"""Vehicle profiles: valid ones load and scale; broken ones name the key."""

import pytest

from ingest.profile import ProfileError, parse_profile

GOOD = """
time_zone = "America/New_York"
[scene]
size_px = [1920, 1080]
[scene.overlay]
clock_box_px = [0, 1030, 700, 1080]
speed_box_px = [1500, 1030, 1900, 1080]
date_order = "dmy"
speed_unit = "MPH"
[cabin]
[cabin.head_crop]
box_px = [440, 210, 840, 510]
"""


def test_good_profile_loads_and_scales_boxes_to_the_video():
    profile = parse_profile(GOOD)
    scene = profile.cameras["scene"]
    assert scene.overlay.date_order == "DMY" and scene.overlay.speed_unit == "mph"
    assert scene.scale_box(scene.overlay.clock_box_px, 960, 540) == (0, 515, 350, 540)
    assert profile.cameras["cabin"].size_px == (1280, 720) and profile.cameras["cabin"].overlay is None


@pytest.mark.parametrize("edit, key", [
    (lambda t: t.replace('time_zone = "America/New_York"', 'time_zone = "Mars/Base"'), "[time_zone]"),
    (lambda t: t.replace('time_zone = "America/New_York"', ""), "[time_zone]"),
    (lambda t: t.replace("[0, 1030, 700, 1080]", "[0, 1030, 700]"), "[scene.overlay.clock_box_px]"),
    (lambda t: t.replace("[1500, 1030, 1900, 1080]", "[1500, 1030, 2100, 1080]"),
     "[scene.overlay.speed_box_px]"),
    (lambda t: t.replace('"dmy"', '"ydm"'), "[scene.overlay.date_order]"),
    (lambda t: t.replace('"MPH"', '"knots"'), "[scene.overlay.speed_unit]"),
    (lambda t: t.replace("date_order", "date_ordr"), "[scene.overlay.date_ordr]"),
    (lambda t: t.replace("[440, 210, 840, 510]", "[440, 210, 1840, 510]"), "[cabin.head_crop.box_px]"),
    (lambda t: t.replace("clock_box_px = [0, 1030, 700, 1080]\n", ""), "[scene.overlay.clock_box_px]"),
    (lambda t: t + "\n[ingest]\nmax_speed_mps = -1\n", "[ingest.max_speed_mps]"),
    (lambda t: t.replace("[scene]", "[scene"), "not valid TOML"),
])
def test_broken_profiles_name_file_and_key(edit, key):
    with pytest.raises(ProfileError) as err:
        parse_profile(edit(GOOD), "P01/profile.toml")
    assert str(err.value).startswith("P01/profile.toml: ") and key in str(err.value)
