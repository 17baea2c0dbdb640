"""The project's Fast DDS profile: installed with the package, set for every process of the
project unless the user has a profile of their own or another RMW."""

import xml.etree.ElementTree as ET

from los_interfaces_py import dds_profile

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_the_profile_is_installed_and_sets_a_tenth_of_a_second_heartbeat():
    root = ET.parse(dds_profile.profile_path()).getroot()
    writer = root.find("f:profiles/f:data_writer", NS)
    assert writer is not None and writer.get("is_default_profile") == "true"
    period = writer.find("f:times/f:heartbeatPeriod", NS)
    seconds = int(period.find("f:sec", NS).text) + int(period.find("f:nanosec", NS).text) * 1e-9
    assert seconds == 0.1


def test_it_is_set_unless_the_user_has_a_profile_or_another_rmw():
    env: dict[str, str] = {}
    assert dds_profile.use_project_profile(env) == str(dds_profile.profile_path())
    assert env[dds_profile.PROFILE_VARIABLE] == str(dds_profile.profile_path())
    mine = {dds_profile.PROFILE_VARIABLE: "/home/me/fastdds.xml"}
    assert dds_profile.use_project_profile(mine) == "/home/me/fastdds.xml"
    assert mine == {dds_profile.PROFILE_VARIABLE: "/home/me/fastdds.xml"}
    cyclone = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    assert dds_profile.use_project_profile(cyclone) == ""
    assert dds_profile.PROFILE_VARIABLE not in cyclone
