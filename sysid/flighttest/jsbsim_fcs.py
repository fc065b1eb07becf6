"""A JSBSim aircraft's flight control system, read and bypassed.

System identification of an airframe wants the surfaces to follow the pilot's inputs,
not a stability augmentation that feeds the aircraft's own response back into them (the
inputs are then correlated with the states, and the manoeuvre is the control law's as
much as the airframe's). JSBSim runs an aircraft's FCS, its ``<flight_control>``
channels and ``<system>`` files, inside every step, so a bypass edits the aircraft's
definition before JSBSim loads it:

* each *bypassed component* reads the pilot's input of its control in place of its
  own input, with that input's sign: the command plus the trim of its axis
  (``fcs/elevator-cmd-norm + fcs/pitch-trim-cmd-norm``, and so on), clipped to
  [-1, 1], summed in a system the bypass adds ahead of the FCS (``sysid bypass``,
  writing :data:`BYPASS_INPUTS`), since JSBSim's trim moves the trim commands; everything downstream of it (actuators,
  surface scaling, mixing, schedules) is kept, and the components upstream of it, the
  augmentation, then drive nothing;
* the default bypass is the components that write the standard surface positions
  (:data:`SURFACE_PROPERTIES`), which is the whole path of a mechanical control system
  (the Cessna's): the aircraft's actuators, if it has any, are bypassed with it. An
  aircraft with a fly-by-wire system names the components to bypass, typically the
  actuators' inputs (JSBSim's f16: ``campaigns/jsbsim_f16.toml``);
* a component may instead be disconnected (``'off'``): its ``<output>`` elements are
  removed, for a component that writes into the bypassed path from the side (JSBSim's
  f16 yaw damper writes the rudder actuator's position, from which the actuator, a
  kinematic component, starts each step);
* the bypass is checked on the rewritten FCS: no pilot or trim command of a bypassed
  control may reach a property the aerodynamics reads other than through the bypass's
  own sums (a control left out of the bypass keeps its FCS path: a bypass may be of
  the yaw channel alone, say). A command
  path left raises :class:`~sysid.errors.CampaignError`, naming the property and the
  components of the path. A property's value is taken from its last writer before the
  reader in the step (else the step's last writer), and a kinematic component reads
  its own output property, as JSBSim's do.

Functions here parse and rewrite XML text; they fly nothing.
"""

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from ..errors import CampaignError

__all__ = ["OFF", "PILOT_COMMANDS", "TRIM_COMMANDS", "BYPASS_INPUTS", "SURFACE_PROPERTIES", "FcsComponent", "fcs_components",
           "aero_inputs", "default_bypass", "bypass_fcs", "command_paths"]

#: The pilot's command of each control, as JSBSim names it.
PILOT_COMMANDS = {"elevator": "fcs/elevator-cmd-norm", "aileron": "fcs/aileron-cmd-norm",
                  "rudder": "fcs/rudder-cmd-norm"}
#: The trim command of each control's axis, which JSBSim's trim adjusts.
TRIM_COMMANDS = {"elevator": "fcs/pitch-trim-cmd-norm", "aileron": "fcs/roll-trim-cmd-norm",
                 "rudder": "fcs/yaw-trim-cmd-norm"}
#: What a bypassed component of each control reads: the command plus its trim.
BYPASS_INPUTS = {c: f"fcs/sysid-bypass-{c}" for c in PILOT_COMMANDS}
#: A bypass entry that disconnects a component: its ``<output>`` elements are removed
#: (it computes its own property still, which the bypassed path no longer reads).
OFF = "off"
#: JSBSim's standard surface positions, and the control that drives each.
SURFACE_PROPERTIES = {"fcs/elevator-pos-rad": "elevator",
                      "fcs/left-aileron-pos-rad": "aileron",
                      "fcs/right-aileron-pos-rad": "aileron",
                      "fcs/rudder-pos-rad": "rudder"}

_PROPERTY = re.compile(r"-?\b([a-z][a-z0-9_\-]*(?:/[a-zA-Z0-9_\-\.\[\]]+)+)")


@dataclass(frozen=True)
class FcsComponent:
    """One FCS component: its property, what it writes and what it reads.

    Attributes
    ----------
    name : str
        Its property (``fcs/<name>``, JSBSim's normalisation of a name without a ``/``).
    kind : str
        The XML tag (``aerosurface_scale``, ``kinematic``, ``pid``, ...).
    writes : tuple of str
        Its own property and its ``<output>`` properties.
    reads : tuple of str
        Every property its definition names (inputs, tests, tables, triggers).
    inputs : tuple of str
        Its ``<input>`` elements' text, sign included.
    source : str
        The file it is defined in (the aircraft's, or a system file's name).
    """

    name: str
    kind: str
    writes: tuple
    reads: tuple
    inputs: tuple
    source: str


def _property_of(name):
    """JSBSim's property of a component ``name`` (FGFCSComponent: a name without a
    ``/`` is put under ``fcs/``, lower-cased, spaces as dashes)."""
    name = name.strip()
    if "/" in name:
        return name
    return "fcs/" + re.sub(r"\s+", "-", name.lower())


def _component(el, source):
    name = _property_of(el.get("name", ""))
    writes = (name,) + tuple(o.text.strip() for o in el.findall("output") if o.text)
    inputs = tuple(i.text.strip() for i in el.findall("input") if i.text)
    text = ET.tostring(el, encoding="unicode")
    # A value attribute names a property when it is not a number (switch tests).
    values = re.findall(r'value="([^"]+)"', text)
    found = _PROPERTY.findall(re.sub(r"<[^>]*>", " ", text)) + [
        v.lstrip("-").strip() for v in values if _PROPERTY.fullmatch(v.strip())]
    reads = {p for p in found if p not in writes}
    if el.tag == "kinematic" and len(writes) > 1:
        # FGKinemat starts each step from its output property's value, so whatever
        # else writes that property before it sets where the surface moves from.
        reads.add(writes[1])
    reads = tuple(sorted(reads))
    return FcsComponent(name, el.tag, writes, reads, inputs, source)


def fcs_components(root, systems=None, source="aircraft"):
    """The FCS components of an aircraft definition, in JSBSim's execution order.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The aircraft file's ``<fdm_config>``.
    systems : dict of str to Element, optional
        The ``<system>`` files the aircraft includes, by their ``file`` name.
    source : str
        The name the aircraft file's components are given as their ``source``.

    Returns
    -------
    list of FcsComponent
    """
    systems = systems or {}
    out = []
    for block in root:
        if block.tag not in ("flight_control", "system", "autopilot"):
            continue
        file = block.get("file")
        el, src = (systems[file], file) if file in systems else (block, source)
        for channel in el.iter("channel"):
            out += [_component(c, src) for c in channel]
    return out


def aero_inputs(root):
    """The ``fcs/`` properties an aircraft's ``<aerodynamics>`` reads, sorted."""
    aero = root.find("aerodynamics")
    if aero is None:
        return ()
    text = re.sub(r"<[^>]*>", " ", ET.tostring(aero, encoding="unicode"))
    return tuple(sorted({p for p in _PROPERTY.findall(text) if p.startswith("fcs/")}))


def default_bypass(components):
    """``{component: control}``: the components that write :data:`SURFACE_PROPERTIES`."""
    out = {}
    for c in components:
        for p in c.writes:
            if p in SURFACE_PROPERTIES:
                out[c.name] = SURFACE_PROPERTIES[p]
    return out


def command_paths(components, targets, cut=(), controls=None):
    """For each property of ``targets`` that a pilot or trim command reaches through
    ``components``, the chain of components from the command to it.

    Parameters
    ----------
    components : list of FcsComponent
    targets : iterable of str
        The properties to reach (those the aerodynamics reads).
    cut : iterable of str
        Components whose reads are ignored (a bypassed component's new input).
    controls : iterable of str, optional
        The controls whose pilot and trim commands are traced (default: all three).

    Returns
    -------
    dict of str to list of str
        ``{target: [command, component, ..., target]}``, only for the targets reached.
    """
    cut = set(cut)
    writers = {}
    for i, c in enumerate(components):
        for p in c.writes:
            writers.setdefault(p, []).append(i)
    controls = PILOT_COMMANDS if controls is None else controls
    commands = {PILOT_COMMANDS[c] for c in controls} | {TRIM_COMMANDS[c] for c in controls}
    end = len(components)

    def source(prop, at):
        # The value a component at ``at`` reads is the last write before it in this
        # step, else the step's last write (the previous step's value).
        ws = writers.get(prop, ())
        before = [i for i in ws if i < at]
        return max(before) if before else (max(ws) if ws else None)

    def reach(prop, at, seen):
        if prop in commands:
            return [prop]
        i = source(prop, at)
        if i is None or i in seen or components[i].name in cut:
            return None
        c = components[i]
        for r in c.reads:
            sub = reach(r, i, seen | {i})
            if sub is not None:
                return sub + ([c.name] if c.name != prop else []) + [prop]
        return None

    return {t: p for t in sorted(set(targets)) if (p := reach(t, end, frozenset()))}


def bypass_fcs(aircraft_xml, bypass=None, systems=None):
    """Rewrite an aircraft definition so that ``bypass``'s components read the pilot's
    commands (the module docstring says what that keeps and what it checks).

    Parameters
    ----------
    aircraft_xml : str
        The aircraft file's text.
    bypass : dict of str to str, optional
        ``{component property: control}`` (controls: the keys of
        :data:`PILOT_COMMANDS`), or ``{component property: 'off'}`` to disconnect a
        component (:data:`OFF`: its ``<output>`` elements removed); default
        :func:`default_bypass`.
    systems : dict of str to str, optional
        The text of the ``<system>`` files the aircraft includes, by ``file`` name.

    Returns
    -------
    (str, dict of str to str, dict of str to str)
        The aircraft file's new text, the new text of each system file that changed,
        and the bypass applied (``{component: control}``).

    Raises
    ------
    CampaignError
        A named component that the FCS lacks, with no single ``<input>`` to replace or
        no ``<output>`` to disconnect; an unknown control; a pilot or trim command that
        still reaches the aerodynamics, in the rewritten FCS, other than through the
        bypass's own sums.
    """
    root = ET.fromstring(aircraft_xml)
    sys_roots = {k: ET.fromstring(v) for k, v in (systems or {}).items()}
    components = fcs_components(root, sys_roots)
    bypass = dict(default_bypass(components) if bypass is None else bypass)
    if not bypass:
        raise CampaignError("FCS bypass: the aircraft has no component writing a standard "
                            f"surface position ({', '.join(SURFACE_PROPERTIES)}); name the "
                            "components to bypass (fcs_bypass).")
    bad = sorted(set(bypass.values()) - set(PILOT_COMMANDS) - {OFF})
    if bad:
        raise CampaignError(f"FCS bypass: unknown control(s) {bad}; valid: "
                            f"{sorted(PILOT_COMMANDS)}, or {OFF!r}.")
    by_name = {c.name: c for c in components}
    unknown = sorted(set(bypass) - set(by_name))
    if unknown:
        raise CampaignError(f"FCS bypass: the aircraft's FCS has no component "
                            f"{unknown}; its components: {sorted(by_name)}.")
    for name, what in bypass.items():
        c = by_name[name]
        if what == OFF and len(c.writes) < 2:
            raise CampaignError(f"FCS bypass: component {name!r} ({c.kind}) has no <output> "
                                f"to disconnect ({OFF!r}).")
        if what != OFF and len(c.inputs) != 1:
            raise CampaignError(f"FCS bypass: component {name!r} ({c.kind}) has "
                                f"{len(c.inputs)} inputs; a bypassed component must have "
                                "exactly one, which the pilot's input replaces.")
    changed = set()
    for src, tree in [("aircraft", root)] + list(sys_roots.items()):
        for channel in tree.iter("channel"):
            for el in channel:
                what = bypass.get(_property_of(el.get("name", "")))
                if what is None:
                    continue
                if what == OFF:
                    for out in el.findall("output"):
                        el.remove(out)
                else:
                    old = el.find("input")
                    sign = "-" if old.text.strip().startswith("-") else ""
                    old.text = sign + BYPASS_INPUTS[what]
                changed.add(src)
    _insert_bypass_inputs(root, sorted(set(bypass.values()) - {OFF}))
    # The check runs on the rewritten FCS: only the bypass's own sums may carry a command.
    left = command_paths(fcs_components(root, sys_roots), aero_inputs(root),
                         cut=BYPASS_INPUTS.values(), controls=set(bypass.values()) - {OFF})
    if left:
        shown = "; ".join(f"{t} <- " + " <- ".join(reversed(p[:-1])) for t, p in left.items())
        raise CampaignError(f"FCS bypass: pilot commands still reach the aerodynamics "
                            f"around the bypass {bypass}: {shown}. Bypass or disconnect "
                            f"({OFF!r}) a component on each of these paths (fcs_bypass).")
    new_systems = {k: ET.tostring(v, encoding="unicode") for k, v in sys_roots.items()
                   if k in changed}
    return ET.tostring(root, encoding="unicode"), new_systems, bypass


def _insert_bypass_inputs(root, controls):
    """Add, ahead of the aircraft's first FCS block, the system that sums each
    control's command and trim into :data:`BYPASS_INPUTS`."""
    system = ET.Element("system", name="sysid bypass")
    channel = ET.SubElement(system, "channel", name="sysid bypass inputs")
    for c in controls:
        summer = ET.SubElement(channel, "summer", name=BYPASS_INPUTS[c])
        ET.SubElement(summer, "input").text = PILOT_COMMANDS[c]
        ET.SubElement(summer, "input").text = TRIM_COMMANDS[c]
        clip = ET.SubElement(summer, "clipto")
        ET.SubElement(clip, "min").text = "-1"
        ET.SubElement(clip, "max").text = "1"
    blocks = [i for i, el in enumerate(root) if el.tag in ("flight_control", "system",
                                                              "autopilot")]
    root.insert(blocks[0] if blocks else len(root), system)
