"""The large-message Fast DDS profile is set only when the user chose nothing else."""

from pioneer_push_predictor.ros.dds import PROFILE, use_large_message_profile


def test_profile_file_is_shipped():
    assert PROFILE.is_file()
    assert "<segment_size>33554432</segment_size>" in PROFILE.read_text()


def test_sets_the_profile_only_when_unset():
    env: dict[str, str] = {}
    assert use_large_message_profile(env) is True
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(PROFILE)
    mine = {"FASTDDS_DEFAULT_PROFILES_FILE": "/etc/my_profile.xml"}
    assert use_large_message_profile(mine) is False
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in mine
    cyclone = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    assert use_large_message_profile(cyclone) is False
    assert len(cyclone) == 1
