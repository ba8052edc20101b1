"""Vehicle profiles: valid ones load and scale; broken ones name the key."""

import pytest

from drivelake.ingest.profile import ProfileError, parse_profile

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
    cabin = profile.cameras["cabin"]
    assert cabin.size_px == (1280, 720) and cabin.overlay is None


@pytest.mark.parametrize("edit, key", [
    (lambda t: t.replace('time_zone = "America/New_York"', 'time_zone = "Mars/Base"'),
     "[time_zone]"),
    (lambda t: t.replace('time_zone = "America/New_York"', ""), "[time_zone]"),
    (lambda t: t.replace("[0, 1030, 700, 1080]", "[0, 1030, 700]"), "[scene.overlay.clock_box_px]"),
    (lambda t: t.replace("[1500, 1030, 1900, 1080]", "[1500, 1030, 2100, 1080]"),
     "[scene.overlay.speed_box_px]"),
    (lambda t: t.replace('"dmy"', '"ydm"'), "[scene.overlay.date_order]"),
    (lambda t: t.replace('"MPH"', '"knots"'), "[scene.overlay.speed_unit]"),
    (lambda t: t.replace("date_order", "date_ordr"), "[scene.overlay.date_ordr]"),
    (lambda t: t.replace("[440, 210, 840, 510]", "[440, 210, 1840, 510]"),
     "[cabin.head_crop.box_px]"),
    (lambda t: t.replace("clock_box_px = [0, 1030, 700, 1080]\n", ""),
     "[scene.overlay.clock_box_px]"),
    (lambda t: t + "\n[ingest]\nmax_speed_mps = -1\n", "[ingest.max_speed_mps]"),
    (lambda t: t.replace("[scene.overlay]", "[scene.ego_mask]\nboxes_px = [[0, 900, 2000, 1080]]"
                                            "\n[scene.overlay]"), "[scene.ego_mask.boxes_px[0]]"),
    (lambda t: t.replace("[scene.overlay]", "[scene.ego_mask]\nhood_row_px = 1200"
                                            "\n[scene.overlay]"), "[scene.ego_mask.hood_row_px]"),
    (lambda t: t.replace("[scene]", "[scene"), "not valid TOML"),
])
def test_broken_profiles_name_file_and_key(edit, key):
    with pytest.raises(ProfileError) as err:
        parse_profile(edit(GOOD), "P01/profile.toml")
    assert str(err.value).startswith("P01/profile.toml: ") and key in str(err.value)


@pytest.mark.parametrize("edit, key, problem", [
    (lambda t: "colour = 3\n" + t, "[colour]", "unknown key"),
    (lambda t: t + "\n[ingest]\nmax_sped_mps = 30\n", "[ingest.max_sped_mps]", "unknown key"),
    (lambda t: t.replace("[cabin.head_crop]", "[cabin.head_crp]"), "[cabin.head_crp]",
     "unknown key"),
    (lambda t: t + "\n[processors.flow]\nx = 1\n", "[processors.flow]", "unknown key"),
    (lambda t: t + "\n[processors.objects]\nmin_scor = 0.4\n", "[processors.objects.min_scor]",
     "unknown key"),
    (lambda t: t + "\n[processors.objects]\nmin_score = \"high\"\n",
     "[processors.objects.min_score]", "must be a number, got 'high'"),
    (lambda t: t + "\n[scene.camera]\nheight_m = \"1.4 m\"\n", "[scene.camera.height_m]",
     "must be a number"),
    (lambda t: t.replace('time_zone = "America/New_York"', "time_zone = -5"), "[time_zone]",
     "(a string), got -5"),
    (lambda t: t.replace('speed_unit = "MPH"', 'speed_unit = "MPH"\nseven_segment = "yes"'),
     "[scene.overlay.seven_segment]", "must be true or false, got 'yes'"),
    (lambda t: t.replace('speed_unit = "MPH"', 'speed_unit = "MPH"\ntext_colour = "amber"'),
     "[scene.overlay.text_colour]", "must be one of ('any', 'yellow'), got 'amber'"),
])
def test_unknown_keys_and_wrong_types_are_refused_with_the_key(edit, key, problem):
    with pytest.raises(ProfileError) as err:
        parse_profile(edit(GOOD), "P01/profile.toml")
    assert str(err.value).startswith(f"P01/profile.toml: {key} ") and problem in str(err.value)


def test_the_parsed_profile_is_typed_and_frozen():
    profile = parse_profile(GOOD + "\n[scene.stopline]\nbox_px = [710, 740, 1210, 840]\n"
                                   "[scene.camera]\nheight_m = 1.4\nhfov_deg = 120\n"
                                   "[processors.objects]\nevery_n_frames = 3\n")
    scene = profile.cameras["scene"]
    assert scene.stopline_box_px == (710.0, 740.0, 1210.0, 840.0)
    assert scene.geometry.height_m == 1.4 and scene.geometry.hfov_deg == 120.0
    assert scene.geometry.horizon_row_px is None
    assert scene.box("stopline", "scene", 960, 540) == (355, 370, 605, 420)
    assert profile.overrides("objects") == {"every_n_frames": 3}
    assert profile.overrides("motion") == {}
    with pytest.raises(AttributeError):
        scene.size_px = (1, 1)


def test_ingest_hashes_the_overlay_and_clock_sections_only():
    base = parse_profile(GOOD)
    roi = parse_profile(GOOD + "\n[scene.stopline]\nbox_px = [710, 740, 1210, 840]\n"
                               "[processors.motion]\nsmooth_frames = 9\n")
    overlay = parse_profile(GOOD.replace("[1500, 1030, 1900, 1080]", "[1480, 1030, 1900, 1080]"))
    zone = parse_profile(GOOD.replace("America/New_York", "America/Chicago"))
    assert roi.ingest_sections() == base.ingest_sections()
    assert overlay.ingest_sections() != base.ingest_sections()
    assert zone.ingest_sections() != base.ingest_sections()


def test_a_profile_for_one_file_needs_no_time_zone_or_overlay():
    profile = parse_profile("[cabin.head_crop]\nbox_px = [440, 210, 840, 510]\n", for_ingest=False)
    assert profile.cameras["cabin"].head_crop_box_px == (440.0, 210.0, 840.0, 510.0)
    with pytest.raises(ProfileError, match=r"\[time_zone\] missing"):
        parse_profile("[cabin.head_crop]\nbox_px = [440, 210, 840, 510]\n")


def test_the_ego_mask_reaches_the_objects_processor_in_video_pixels():
    from drivelake.processors.objects import profile_mask

    text = GOOD.replace("[scene.overlay]", "[scene.ego_mask]\nhood_row_px = 900\n"
                                           "boxes_px = [[0, 0, 400, 60]]\n[scene.overlay]")
    mask = profile_mask(parse_profile(text).cameras["scene"], 960, 540)
    assert mask.hood_row_px == 450
    assert mask.boxes_px == ((0, 0, 200, 30), (0, 515, 350, 540), (750, 515, 950, 540))
