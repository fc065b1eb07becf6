"""A JSBSim aircraft's FCS bypassed (sysid.flighttest.jsbsim_fcs): the graph of its
components, the rewrite and its check on small definitions, then flown in JSBSim."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sysid.errors import CampaignError
from sysid.flighttest.jsbsim_fcs import (BYPASS_INPUTS, aero_inputs, bypass_fcs,
                                         command_paths, default_bypass, fcs_components)

# A fly-by-wire pitch channel (a rate loop, an actuator, the surface), a mechanical roll
# channel with the right aileron's input negated, and an aerodynamics that reads the
# elevator, the left aileron and the actuator's normalised position.
_FBW = """<fdm_config name="toy">
 <flight_control name="toy">
  <channel name="Pitch">
   <summer name="fcs/pitch-error">
    <input>fcs/elevator-cmd-norm</input>
    <input>-velocities/q-rad_sec</input>
   </summer>
   <pid name="fcs/pitch-pid">
    <input>fcs/pitch-error</input>
    <kp>2.0</kp>
   </pid>
   <kinematic name="fcs/elevator-actuator">
    <input>fcs/pitch-pid</input>
    <traverse><setting><position>-1</position><time>0.3</time></setting>
     <setting><position>1</position><time>0.3</time></setting></traverse>
    <output>fcs/elevator-pos-norm</output>
   </kinematic>
   <aerosurface_scale name="Elevator Control">
    <input>fcs/elevator-pos-norm</input>
    <range><min>-0.4</min><max>0.4</max></range>
    <output>fcs/elevator-pos-rad</output>
   </aerosurface_scale>
  </channel>
  <channel name="Roll">
   <summer name="fcs/roll-trim-sum">
    <input>fcs/aileron-cmd-norm</input>
    <input>fcs/roll-trim-cmd-norm</input>
   </summer>
   <aerosurface_scale name="fcs/left-aileron-control">
    <input>fcs/roll-trim-sum</input>
    <range><min>-0.3</min><max>0.3</max></range>
    <output>fcs/left-aileron-pos-rad</output>
   </aerosurface_scale>
   <aerosurface_scale name="fcs/right-aileron-control">
    <input>-fcs/roll-trim-sum</input>
    <range><min>-0.3</min><max>0.3</max></range>
    <output>fcs/right-aileron-pos-rad</output>
   </aerosurface_scale>
  </channel>
 </flight_control>
 <aerodynamics>
  <axis name="PITCH"><function name="aero/cm"><product>
   <property>fcs/elevator-pos-rad</property><property>fcs/elevator-pos-norm</property>
  </product></function></axis>
  <axis name="ROLL"><function name="aero/cl"><product>
   <property>fcs/left-aileron-pos-rad</property><value>-0.1</value>
  </product></function></axis>
 </aerodynamics>
</fdm_config>"""


def _input_of(xml_text, name):
    root = ET.fromstring(xml_text)
    for el in root.iter():
        if el.get("name") == name:
            return el.find("input").text
    raise KeyError(name)


def test_the_components_read_and_write_what_their_definitions_name():
    root = ET.fromstring(_FBW)
    comps = {c.name: c for c in fcs_components(root)}
    assert list(comps) == ["fcs/pitch-error", "fcs/pitch-pid", "fcs/elevator-actuator",
                           "fcs/elevator-control", "fcs/roll-trim-sum",
                           "fcs/left-aileron-control", "fcs/right-aileron-control"]
    assert comps["fcs/pitch-error"].reads == ("fcs/elevator-cmd-norm", "velocities/q-rad_sec")
    assert comps["fcs/elevator-control"].writes == ("fcs/elevator-control",
                                                     "fcs/elevator-pos-rad")
    assert comps["fcs/right-aileron-control"].inputs == ("-fcs/roll-trim-sum",)
    assert aero_inputs(root) == ("fcs/elevator-pos-norm", "fcs/elevator-pos-rad",
                                 "fcs/left-aileron-pos-rad")
    assert default_bypass(comps.values()) == {"fcs/elevator-control": "elevator",
                                               "fcs/left-aileron-control": "aileron",
                                               "fcs/right-aileron-control": "aileron"}
    paths = command_paths(list(comps.values()), aero_inputs(root))
    assert paths["fcs/elevator-pos-rad"] == [
        "fcs/elevator-cmd-norm", "fcs/pitch-error", "fcs/pitch-pid", "fcs/elevator-actuator",
        "fcs/elevator-pos-norm", "fcs/elevator-control", "fcs/elevator-pos-rad"]


def test_a_property_read_is_the_last_one_written_before_the_reader():
    # Two components write fcs/x: the reader sees the later one, whose input is no
    # command, so no command reaches the aerodynamics through it.
    xml = """<fdm_config><flight_control><channel name="c">
     <pure_gain name="fcs/a"><input>fcs/rudder-cmd-norm</input><gain>1</gain>
      <output>fcs/x</output></pure_gain>
     <pure_gain name="fcs/b"><input>velocities/r-rad_sec</input><gain>1</gain>
      <output>fcs/x</output></pure_gain>
     <pure_gain name="fcs/rudder-control"><input>fcs/x</input><gain>1</gain>
      <output>fcs/rudder-pos-rad</output></pure_gain>
    </channel></flight_control></fdm_config>"""
    comps = fcs_components(ET.fromstring(xml))
    assert command_paths(comps, ["fcs/rudder-pos-rad"]) == {}
    # Swap the two writers, and the command reaches it.
    swapped = [comps[1], comps[0], comps[2]]
    assert command_paths(swapped, ["fcs/rudder-pos-rad"])["fcs/rudder-pos-rad"][0] == \
        "fcs/rudder-cmd-norm"


def test_the_bypass_feeds_each_component_its_command_and_trim_with_its_sign():
    text, systems, applied = bypass_fcs(_FBW, {"fcs/elevator-actuator": "elevator",
                                               "fcs/left-aileron-control": "aileron",
                                               "fcs/right-aileron-control": "aileron"})
    assert systems == {}
    assert _input_of(text, "fcs/elevator-actuator") == BYPASS_INPUTS["elevator"]
    assert _input_of(text, "fcs/left-aileron-control") == BYPASS_INPUTS["aileron"]
    assert _input_of(text, "fcs/right-aileron-control") == "-" + BYPASS_INPUTS["aileron"]
    root = ET.fromstring(text)
    # The summing system comes first, so that it runs before the FCS in each step.
    first = root[0]
    assert first.tag == "system" and first.get("name") == "sysid bypass"
    sums = {s.get("name"): [i.text for i in s.findall("input")] for s in first.iter("summer")}
    assert sums == {BYPASS_INPUTS["aileron"]: ["fcs/aileron-cmd-norm", "fcs/roll-trim-cmd-norm"],
                    BYPASS_INPUTS["elevator"]: ["fcs/elevator-cmd-norm",
                                                "fcs/pitch-trim-cmd-norm"]}
    # The rest of the definition is untouched.
    assert ET.tostring(root.find("aerodynamics")) == \
        ET.tostring(ET.fromstring(_FBW).find("aerodynamics"))


def test_a_command_left_around_the_bypass_is_refused_with_its_path():
    # The default bypasses the surface scaling, but the aerodynamics still reads the
    # actuator's position, which the pitch loop drives.
    with pytest.raises(CampaignError, match=r"fcs/elevator-pos-norm <- fcs/elevator-actuator"
                                            r" <- fcs/pitch-pid <- fcs/pitch-error <- "
                                            r"fcs/elevator-cmd-norm"):
        bypass_fcs(_FBW)
    # A bypass of the roll channel alone leaves the pitch channel's FCS path, as asked.
    _, _, applied = bypass_fcs(_FBW, {"fcs/left-aileron-control": "aileron",
                                      "fcs/right-aileron-control": "aileron"})
    assert set(applied.values()) == {"aileron"}
    with pytest.raises(CampaignError, match="has no component.*fcs/pitch-pid"):
        bypass_fcs(_FBW, {"fcs/nothing": "elevator"})
    with pytest.raises(CampaignError, match="2 inputs"):
        bypass_fcs(_FBW, {"fcs/roll-trim-sum": "aileron"})
    with pytest.raises(CampaignError, match="unknown control"):
        bypass_fcs(_FBW, {"fcs/elevator-control": "canard"})


def test_a_component_writing_into_the_bypassed_path_is_found_and_disconnected():
    # A yaw damper writes the rudder actuator's position; the actuator (a kinematic
    # component, as JSBSim's FGKinemat) starts each step from it, so bypassing the
    # actuator's input alone leaves the damper, and the rudder command it reads, on the
    # path to the rudder.
    xml = """<fdm_config><flight_control><channel name="Yaw">
     <summer name="fcs/yaw-error"><input>fcs/rudder-cmd-norm</input>
      <input>velocities/r-rad_sec</input></summer>
     <pid name="fcs/yaw-damper"><input>fcs/yaw-error</input><kp>0.1</kp>
      <output>fcs/rudder-pos-norm</output></pid>
     <kinematic name="fcs/rudder-actuator"><input>fcs/yaw-error</input>
      <traverse><setting><position>-1</position><time>0.4</time></setting>
       <setting><position>1</position><time>0.4</time></setting></traverse>
      <output>fcs/rudder-pos-norm</output></kinematic>
     <aerosurface_scale name="fcs/rudder-control"><input>fcs/rudder-pos-norm</input>
      <range><min>-0.5</min><max>0.5</max></range>
      <output>fcs/rudder-pos-rad</output></aerosurface_scale>
    </channel></flight_control>
    <aerodynamics><function name="aero/cn"><property>fcs/rudder-pos-rad</property>
    </function></aerodynamics></fdm_config>"""
    with pytest.raises(CampaignError, match="fcs/rudder-actuator <- fcs/rudder-pos-norm <- "
                                            "fcs/yaw-damper"):
        bypass_fcs(xml, {"fcs/rudder-actuator": "rudder"})
    text, _, _ = bypass_fcs(xml, {"fcs/rudder-actuator": "rudder", "fcs/yaw-damper": "off"})
    damper = [el for el in ET.fromstring(text).iter("pid")][0]
    assert damper.findall("output") == [] and damper.find("input").text == "fcs/yaw-error"
    with pytest.raises(CampaignError, match="no <output>"):
        bypass_fcs(xml, {"fcs/rudder-actuator": "rudder", "fcs/yaw-error": "off"})


def test_campaign_files_carry_the_fcs_settings(tmp_path):
    from sysid.flighttest.campaign import campaign_to_toml, load_campaign, thesis_campaign

    bypass = {"fcs/elevator-position-normalized": "elevator", "fcs/aileron-position": "aileron"}
    c = thesis_campaign().replace(plant="jsbsim:f16", fcs="bypassed", fcs_bypass=bypass)
    text = campaign_to_toml(c)
    assert 'fcs = "bypassed"' in text
    path = tmp_path / "c.toml"
    path.write_text(text)
    back = load_campaign(path)
    assert back.fcs == "bypassed" and back.fcs_bypass == bypass
    with pytest.raises(CampaignError, match="fcs"):
        thesis_campaign().replace(plant="jsbsim:f16", fcs="off")
    with pytest.raises(CampaignError, match="needs fcs"):
        thesis_campaign().replace(plant="jsbsim:f16", fcs_bypass=bypass)
    with pytest.raises(CampaignError, match="'elevator', 'aileron' or 'rudder', or is"):
        thesis_campaign().replace(plant="jsbsim:f16", fcs="bypassed",
                                  fcs_bypass={"fcs/x": "canard"})
    with pytest.raises(CampaignError, match="JSBSim plant's"):
        thesis_campaign().replace(fcs="bypassed")
    with pytest.raises(CampaignError, match="aero_effects.*'propwash'"):
        thesis_campaign().replace(plant="jsbsim:c172p", aero_effects=("ground_effect",))
    with pytest.raises(CampaignError, match="JSBSim plant's"):
        thesis_campaign().replace(aero_effects=("propwash",))


# --- flown in JSBSim ---------------------------------------------------------------------

# JSBSim's F-16 bypassed at every actuator's input, its yaw damper disconnected; the
# campaign's own bypass is of the yaw channel alone.
_F16_EVERY_ACTUATOR = (("fcs/elevator-position-normalized", "elevator"),
                       ("fcs/aileron-position", "aileron"), ("fcs/aileron-control", "aileron"),
                       ("fcs/rudder-position", "rudder"), ("fcs/yaw-load-pid", "off"))


def _f16_campaign_bypass():
    from pathlib import Path

    from sysid.flighttest.campaign import load_campaign

    path = Path(__file__).parents[3] / "campaigns" / "jsbsim_f16.toml"
    return tuple(load_campaign(path).fcs_bypass.items())


def _doublet(t, amp):
    return np.where((t > 1.0) & (t < 1.5), amp, 0.0) - np.where((t >= 1.5) & (t < 2.0), amp, 0.0)


def test_a_cessna_with_its_mechanical_controls_bypassed_flies_as_before():
    pytest.importorskip("jsbsim")
    from sysid.flighttest.jsbsim_plant import JSBSimPlant, fly_record

    t = np.arange(0.0, 4.0, 0.02)
    inputs = {"elevator": _doublet(t, 0.1), "rudder": _doublet(t, -0.1)}
    kept = fly_record(JSBSimPlant("c172p"), 0.16, 5000.0, t, inputs)
    bypassed = fly_record(JSBSimPlant("c172p", fcs="bypassed"), 0.16, 5000.0, t, inputs)
    assert bypassed.meta["fcs"] == "bypassed"
    assert bypassed.meta["fcs_bypass"] == {"fcs/elevator-control": "elevator",
                                           "fcs/left-aileron-control": "aileron",
                                           "fcs/right-aileron-control": "aileron",
                                           "fcs/rudder-control": "rudder"}
    # Its controls are a static gearing of stick and trim, so the bypass changes nothing.
    for col in ("alpha_rad", "q_rps", "r_rps", "elevator_deg", "rudder_deg", "true_cm"):
        assert_allclose(bypassed.data[col], kept.data[col], rtol=0, atol=1e-12, err_msg=col)


def test_the_f16_bypassed_moves_its_surfaces_only_with_the_inputs():
    pytest.importorskip("jsbsim")
    from sysid.flighttest.jsbsim_plant import JSBSimPlant, fly_record, shaped_inputs

    t = np.arange(0.0, 4.0, 0.01)
    bypassed = JSBSimPlant("f16", fcs="bypassed", fcs_bypass=_F16_EVERY_ACTUATOR)
    with pytest.raises(CampaignError, match="fcs/aileron-pos-rad"):
        fly_record(JSBSimPlant("f16", fcs="bypassed"), 0.6, 10000.0, t)
    trim = fly_record(bypassed, 0.6, 10000.0, t[:3]).meta["trim_residual"]
    assert max(abs(trim[k]) for k in ("udot", "vdot", "wdot")) < 1e-3       # ft/s^2
    assert max(abs(trim[k]) for k in ("pdot", "qdot", "rdot")) < 1e-4       # rad/s^2
    rudder = {"rudder": _doublet(t, 0.05)}
    kept = fly_record(JSBSimPlant("f16"), 0.6, 10000.0, t, rudder).data
    free = fly_record(bypassed, 0.6, 10000.0, t, rudder).data
    # Kept, the yaw response feeds back into the pitch and roll loops (measured: 1.2e-3
    # and 1.9e-2 deg s.d.); bypassed, those surfaces hold their trim.
    assert kept["elevator_deg"].std() > 5e-4 and kept["aileron_deg"].std() > 5e-3
    assert free["elevator_deg"].std() < 1e-12 and free["aileron_deg"].std() < 1e-8
    # The elevator and the rudder are the shaped commands through the actuators and the
    # surfaces' travel (0.436 and 0.524 rad per unit), exactly: no pitch loop and no yaw
    # damper act on them. Kept, the damper takes most of the rudder away.
    amp = _doublet(t, 0.05)
    shaped = np.degrees(shaped_inputs({"e": amp}, 0.01, bypassed.input_lag_s)["e"])
    flown = fly_record(bypassed, 0.6, 10000.0, t, {"elevator": amp}).data["elevator_deg"]
    assert_allclose(flown - flown[0], 0.436 * shaped, rtol=0, atol=1e-9)
    assert_allclose(free["rudder_deg"] - free["rudder_deg"][0], 0.524 * shaped, rtol=0,
                    atol=1e-9)
    assert np.ptp(kept["rudder_deg"]) < 0.5 * np.ptp(free["rudder_deg"])
    # The campaign's bypass, of the yaw channel alone: the same rudder, while the pitch
    # and roll loops still act (on the elevator, as kept).
    yaw = fly_record(JSBSimPlant("f16", fcs="bypassed", fcs_bypass=_f16_campaign_bypass()),
                     0.6, 10000.0, t, rudder).data
    assert_allclose(yaw["rudder_deg"] - yaw["rudder_deg"][0], 0.524 * shaped, rtol=0,
                    atol=1e-9)
    assert yaw["elevator_deg"].std() > 5e-4


def test_the_f16_logs_the_leading_edge_flap_its_fcs_schedules():
    pytest.importorskip("jsbsim")
    from sysid.flighttest.jsbsim_plant import JSBSimPlant, fly_record

    t = np.arange(0.0, 0.1, 0.01)
    # JSBSim's F-16 sets its flap to 0.262 rad above 5 deg of alpha (f16.xml, "Leading
    # Edge Flap"): trimmed at Mach 0.3 (alpha 10.7 deg) it is out, at Mach 0.6 (1.5 deg) in.
    slow = fly_record(JSBSimPlant("f16"), 0.3, 10000.0, t)
    fast = fly_record(JSBSimPlant("f16"), 0.6, 10000.0, t)
    assert slow.meta["trim"]["alpha_deg"] > 5.0 > fast.meta["trim"]["alpha_deg"]
    assert_allclose(slow.data["lef_deg"], np.degrees(0.262), rtol=0, atol=1e-9)
    assert_allclose(fast.data["lef_deg"], 0.0, rtol=0, atol=0)
    cessna = fly_record(JSBSimPlant("c172p"), 0.16, 5000.0, t)
    assert not cessna.data["lef_deg"].any()
    # Each log says where its flap came from: a campaign then measures the F-16's with
    # its sensors, in and out, and carries the Cessna's 0 unmeasured.
    assert slow.meta["lef_property"] == fast.meta["lef_property"] == "fcs/lef-pos-rad"
    assert cessna.meta["lef_property"] is None
