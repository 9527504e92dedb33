"""Generator of the shipped rover URDFs (``wtim_gym/assets/rovers/*.urdf``).

The URDFs are committed; this module is their source. Every link is described as a set of solid
primitives (boxes and cylinders with a mass each); the link's ``<inertial>`` (mass, centre of mass
and full inertia tensor about it, in the link frame) is *computed* from those solids with the
parallel-axis theorem, never typed in by hand. Regenerate after changing a number here::

    python -m wtim_gym.assets._urdfgen          # rewrites wtim_gym/assets/rovers/*.urdf

``tests/test_rover_assets.py`` checks that the committed files equal the generator's output.

Conventions of all the rovers
-----------------------------
* Base link frame: x forward, y left, z up; the base link origin is the geometric centre of the
  wheel contact patch rectangle lifted to axle height (for the rocker-bogie: see :func:`mer`).
* Every wheel joint is ``continuous`` with axis ``0 1 0``: the axle is the wheel link's y axis
  (the soil frame's y2). With the joint at zero, each wheel link frame is parallel to the base
  frame (for steered wheels: to the steering link frame). A positive joint velocity rolls the
  rover forward on every wheel, left and right (omega_y > 0, paper convention).
* Wheels are solid cylinders: I_axle = m r^2 / 2, I_diametral = m (3 r^2 + b^2) / 12.
* Collision shapes: the chassis box (belly contact) and the wheel cylinders (the WTIM coupling
  disables wheel-ground collisions; they stay for rocks and rigid-contact benchmarks). Suspension
  links have no collision shape.
* Only primitive shapes; no meshes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Joint", "Link", "Solid", "ROVER_BUILDERS", "build_urdf", "composite_inertia", "main"]


@dataclass
class Solid:
    """A homogeneous primitive solid of a link.

    shape: ``"box"`` (size = (lx, ly, lz) [m]), ``"cyl_y"`` or ``"cyl_z"`` (size = (radius, length)
    [m], axis along the link's y or z axis). mass [kg]. xyz [m]: centre in the link frame.
    pitch [rad]: rotation about the link y axis (beams lying in the x-z plane).
    """

    shape: str
    size: tuple[float, ...]
    mass: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pitch: float = 0.0
    collision: bool = False
    visual: bool = True
    material: str = "grey"

    def local_inertia(self) -> np.ndarray:
        """Inertia tensor [kg m^2] about the solid's centre, in the solid's own frame."""
        m = self.mass
        if self.shape == "box":
            lx, ly, lz = self.size
            return np.diag([m * (ly * ly + lz * lz) / 12.0,
                            m * (lx * lx + lz * lz) / 12.0,
                            m * (lx * lx + ly * ly) / 12.0])
        r, h = self.size
        axial = 0.5 * m * r * r
        diam = m * (3.0 * r * r + h * h) / 12.0
        if self.shape == "cyl_y":
            return np.diag([diam, axial, diam])
        if self.shape == "cyl_z":
            return np.diag([diam, diam, axial])
        raise ValueError(f"unknown shape {self.shape!r}")

    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.pitch), math.sin(self.pitch)
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass
class Link:
    name: str
    solids: list[Solid]


@dataclass
class Joint:
    """A URDF joint. xyz [m] of the child frame in the parent frame; axis in the child frame."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    lower: float | None = None
    upper: float | None = None
    effort: float = 0.0
    velocity: float = 100.0
    damping: float = 0.0
    friction: float = 0.0
    extra: dict = field(default_factory=dict)


def composite_inertia(solids: list[Solid]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of mass [m] and inertia tensor about it [kg m^2] of a set of solids."""
    m = sum(s.mass for s in solids)
    if m <= 0.0:
        raise ValueError("a link needs a positive mass")
    c = sum(s.mass * np.asarray(s.xyz, dtype=float) for s in solids) / m
    inertia = np.zeros((3, 3))
    for s in solids:
        rot = s.rotation()
        d = np.asarray(s.xyz, dtype=float) - c
        inertia += rot @ s.local_inertia() @ rot.T
        inertia += s.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return m, c, inertia


def beam(p0, p1, mass, section=(0.04, 0.04), material="grey") -> Solid:
    """A box beam from point p0 to p1 lying in (or parallel to) the link's x-z plane."""
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    d = p1 - p0
    length = math.hypot(d[0], d[2])
    pitch = math.atan2(-d[2], d[0])
    mid = 0.5 * (p0 + p1)
    return Solid("box", (length, section[0], section[1]), mass, tuple(mid.tolist()), pitch,
                 material=material)


# ----------------------------------------------------------------------------------------------
# URDF writer
# ----------------------------------------------------------------------------------------------

_MATERIALS = {
    "grey": (0.55, 0.55, 0.55, 1.0),
    "dark": (0.15, 0.15, 0.15, 1.0),
    "yellow": (0.95, 0.75, 0.10, 1.0),
    "gold": (0.80, 0.65, 0.35, 1.0),
    "olive": (0.33, 0.40, 0.22, 1.0),
    "white": (0.90, 0.90, 0.90, 1.0),
}


def _f(x: float) -> str:
    v = float(x)
    if abs(v) < 1e-15:
        v = 0.0
    return f"{v:.10g}"


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def _geometry(s: Solid) -> str:
    if s.shape == "box":
        return f'<box size="{_vec(s.size)}"/>'
    return f'<cylinder radius="{_f(s.size[0])}" length="{_f(s.size[1])}"/>'


def _rpy(s: Solid) -> str:
    if s.shape == "cyl_y":
        return _vec((math.pi / 2.0, 0.0, 0.0))
    return _vec((0.0, s.pitch, 0.0))


def build_urdf(name: str, links: list[Link], joints: list[Joint], comment: str) -> str:
    out = ['<?xml version="1.0"?>',
           "<!-- GENERATED by wtim_gym/assets/_urdfgen.py: do not edit by hand; edit the generator",
           "     and run `python -m wtim_gym.assets._urdfgen`. Inertias are computed from the",
           "     listed solids (solid cylinders about the axle: m r^2/2; boxes: m(a^2+b^2)/12).",
           f"     {comment} -->",
           f'<robot name="{name}">']
    for mat, rgba in _MATERIALS.items():
        out.append(f'  <material name="{mat}"><color rgba="{_vec(rgba)}"/></material>')
    for link in links:
        m, c, inertia = composite_inertia(link.solids)
        out.append(f'  <link name="{link.name}">')
        out.append("    <inertial>")
        out.append(f'      <origin xyz="{_vec(c)}" rpy="0 0 0"/>')
        out.append(f'      <mass value="{_f(m)}"/>')
        out.append(
            f'      <inertia ixx="{_f(inertia[0, 0])}" ixy="{_f(inertia[0, 1])}" '
            f'ixz="{_f(inertia[0, 2])}" iyy="{_f(inertia[1, 1])}" iyz="{_f(inertia[1, 2])}" '
            f'izz="{_f(inertia[2, 2])}"/>'
        )
        out.append("    </inertial>")
        for s in link.solids:
            if s.visual:
                out.append("    <visual>")
                out.append(f'      <origin xyz="{_vec(s.xyz)}" rpy="{_rpy(s)}"/>')
                out.append(f"      <geometry>{_geometry(s)}</geometry>")
                out.append(f'      <material name="{s.material}"/>')
                out.append("    </visual>")
        for s in link.solids:
            if s.collision:
                out.append("    <collision>")
                out.append(f'      <origin xyz="{_vec(s.xyz)}" rpy="{_rpy(s)}"/>')
                out.append(f"      <geometry>{_geometry(s)}</geometry>")
                out.append("    </collision>")
        out.append("  </link>")
    for j in joints:
        out.append(f'  <joint name="{j.name}" type="{j.type}">')
        out.append(f'    <parent link="{j.parent}"/>')
        out.append(f'    <child link="{j.child}"/>')
        out.append(f'    <origin xyz="{_vec(j.xyz)}" rpy="0 0 0"/>')
        out.append(f'    <axis xyz="{_vec(j.axis)}"/>')
        if j.type in ("revolute", "prismatic"):
            out.append(f'    <limit lower="{_f(j.lower)}" upper="{_f(j.upper)}" '
                       f'effort="{_f(j.effort)}" velocity="{_f(j.velocity)}"/>')
        elif j.type == "continuous":
            out.append(f'    <limit effort="{_f(j.effort)}" velocity="{_f(j.velocity)}"/>')
        out.append(f'    <dynamics damping="{_f(j.damping)}" friction="{_f(j.friction)}"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _wheel(name: str, radius: float, width: float, mass: float, material="dark") -> Link:
    return Link(name, [Solid("cyl_y", (radius, width), mass, collision=True, material=material)])


# ----------------------------------------------------------------------------------------------
# The rovers
# ----------------------------------------------------------------------------------------------

#: Husky-class 4-wheel skid-steer rover. Wheel and geometry figures: Clearpath Husky URDF and spec
#: sheet (docs/rovers.md): r 0.1651 m, width 0.1143 m, wheelbase 0.512 m, track 0.571 m, wheel mass
#: 2.637 kg (Husky URDF), ground clearance 0.13 m; chassis mass chosen so the total is 50.0 kg.
HUSKY = dict(
    wheel_radius=0.1651, wheel_width=0.1143, wheel_mass=2.637,
    wheelbase=0.512, track=0.571,
    chassis_mass=50.0 - 4 * 2.637,            # 39.452 kg
    chassis_size=(0.85, 0.44, 0.22),          # fits between the wheels (inner faces at |y| 0.228)
    ground_clearance=0.13,
)


def husky() -> tuple[list[Link], list[Joint], str]:
    p = HUSKY
    r = p["wheel_radius"]
    lx, ly, lz = p["chassis_size"]
    cz = p["ground_clearance"] - r + lz / 2.0          # chassis box centre above the axle plane
    base = Link("base_link", [
        Solid("box", (lx, ly, lz), p["chassis_mass"], (0.0, 0.0, cz), collision=True,
              material="yellow"),
    ])
    links = [base]
    joints = []
    hx, hy = p["wheelbase"] / 2.0, p["track"] / 2.0
    for name, sx, sy in (("front_left", 1, 1), ("front_right", 1, -1),
                         ("rear_left", -1, 1), ("rear_right", -1, -1)):
        links.append(_wheel(f"{name}_wheel", r, p["wheel_width"], p["wheel_mass"]))
        joints.append(Joint(f"{name}_wheel_joint", "continuous", "base_link", f"{name}_wheel",
                            (sx * hx, sy * hy, 0.0), effort=100.0, velocity=20.0))
    return links, joints, "Husky-class skid-steer rover, 50.0 kg (see configs/rovers/husky.yaml)."


#: MER-class rocker-bogie rover (scaled). Published: mass 174-185 kg, six 0.26 m diameter wheels,
#: four steered corner wheels, rocker-bogie with a differential (docs/rovers.md). The lengths and
#: the mass split below are model assumptions (documented in docs/rovers.md), chosen so that on
#: level ground each wheel carries one sixth of the weight: the rocker pivot sits above the point
#: that splits front wheel : bogie pivot as 2 : 1 and the bogie pivot midway between its wheels.
MER = dict(
    wheel_radius=0.13, wheel_width=0.16, wheel_mass=2.0,
    x_front=0.55, x_middle=0.0, x_rear=-0.55, wheel_y=0.55,
    rocker_pivot=(0.0, 0.40, 0.43),           # ground frame (x, |y|, z) of the rocker pivot
    bogie_pivot=(-0.275, 0.45, 0.28),
    steer_top_z=0.30,                         # steering axis top (joint) height above ground
    chassis_mass=139.0, chassis_size=(1.10, 0.66, 0.26), chassis_centre_z=0.43,
    rocker_front_mass=3.5, rocker_rear_mass=2.5,    # rocker 6.0 kg
    bogie_front_mass=2.0, bogie_rear_mass=2.0,      # bogie 4.0 kg
    steer_mass=1.0,                                 # steering actuator + bracket, each
    rotor_mass=0.05, rotor_radius=0.0125, rotor_length=0.05,   # 25 mm motor rotor, per wheel
    rocker_limit=0.6, bogie_limit=0.8, steer_limit=math.radians(100.0),
)


def _rotor(wheel: str) -> Link:
    p = MER
    return Link(f"{wheel}_rotor", [Solid("cyl_y", (p["rotor_radius"], p["rotor_length"]),
                                         p["rotor_mass"], material="dark", visual=False)])


def _rotor_joint(wheel: str, parent: str, xyz) -> Joint:
    return Joint(f"{wheel}_rotor_joint", "continuous", parent, f"{wheel}_rotor", tuple(xyz),
                 effort=100.0, velocity=1.0e4)


#: MER with an actuated wheelbase (``mer_inch``, a feasibility prototype for inching): each
#: rocker's front arm ends in a prismatic slide along the rocker's x axis that carries the front
#: steering bracket, stroke +-``slide_stroke`` m around MER's 0.55 m, so the front wheel moves
#: relative to the bogie (the other wheel group). 0.5 kg of the rocker's front arm is the slide
#: link, so the total mass stays 175.0 kg.
MER_INCH = dict(slide_stroke=0.15, slide_mass=0.5, slide_effort=5000.0, slide_velocity=0.2)


def mer(slides: bool = False) -> tuple[list[Link], list[Joint], str]:
    p = MER
    q = MER_INCH
    r = p["wheel_radius"]
    zc = p["chassis_centre_z"]                 # base link origin = chassis box centre
    def g2b(x, y, z):                          # ground frame -> base link frame
        return np.array([x, y, z - zc])
    links = [Link("base_link", [Solid("box", p["chassis_size"], p["chassis_mass"],
                                      collision=True, material="gold")])]
    joints: list[Joint] = []
    steer_len = p["steer_top_z"] - r
    wheel_mass = p["wheel_mass"] - p["rotor_mass"]   # the motor rotor is its own link
    for side, sy in (("left", 1.0), ("right", -1.0)):
        rp = g2b(p["rocker_pivot"][0], sy * p["rocker_pivot"][1], p["rocker_pivot"][2])
        bp = g2b(p["bogie_pivot"][0], sy * p["bogie_pivot"][1], p["bogie_pivot"][2])
        front_top = g2b(p["x_front"], sy * p["wheel_y"], p["steer_top_z"])
        rear_top = g2b(p["x_rear"], sy * p["wheel_y"], p["steer_top_z"])
        middle = g2b(p["x_middle"], sy * p["wheel_y"], r)
        # rocker link frame at its pivot
        f_rel = front_top - rp
        b_rel = bp - rp
        front_arm_mass = p["rocker_front_mass"] - (q["slide_mass"] if slides else 0.0)
        links.append(Link(f"{side}_rocker", [
            beam((0, 0.5 * f_rel[1], 0), (f_rel[0], 0.5 * f_rel[1], f_rel[2]),
                 front_arm_mass, material="white"),
            beam((0, 0.5 * b_rel[1], 0), (b_rel[0], 0.5 * b_rel[1], b_rel[2]),
                 p["rocker_rear_mass"], material="white"),
        ]))
        joints.append(Joint(f"{side}_rocker_joint", "revolute", "base_link", f"{side}_rocker",
                            tuple(rp), lower=-p["rocker_limit"], upper=p["rocker_limit"],
                            effort=1000.0, velocity=10.0))
        # bogie link frame at its pivot
        m_rel = middle - bp
        r_rel = rear_top - bp
        links.append(Link(f"{side}_bogie", [
            beam((0, 0.5 * m_rel[1], 0), (m_rel[0], 0.5 * m_rel[1], m_rel[2]),
                 p["bogie_front_mass"], material="white"),
            beam((0, 0.5 * r_rel[1], 0), (r_rel[0], 0.5 * r_rel[1], r_rel[2]),
                 p["bogie_rear_mass"], material="white"),
        ]))
        joints.append(Joint(f"{side}_bogie_joint", "revolute", f"{side}_rocker", f"{side}_bogie",
                            tuple(b_rel), lower=-p["bogie_limit"], upper=p["bogie_limit"],
                            effort=1000.0, velocity=10.0))
        # steering links (vertical axis through the wheel centre) and wheels
        front_parent, front_origin = f"{side}_rocker", rp
        if slides:
            slide = f"{side}_front_slide"
            links.append(Link(slide, [Solid("box", (0.20, 0.05, 0.05), q["slide_mass"],
                                            material="yellow")]))
            joints.append(Joint(f"{slide}_joint", "prismatic", f"{side}_rocker", slide,
                                tuple(front_top - rp), axis=(1.0, 0.0, 0.0),
                                lower=-q["slide_stroke"], upper=q["slide_stroke"],
                                effort=q["slide_effort"], velocity=q["slide_velocity"]))
            front_parent, front_origin = slide, front_top
        for pos, parent, top, origin in (("front", front_parent, front_top, front_origin),
                                         ("rear", f"{side}_bogie", rear_top, bp)):
            steer = f"{side}_{pos}_steer"
            links.append(Link(steer, [Solid("box", (0.05, 0.05, steer_len), p["steer_mass"],
                                            (0.0, 0.0, -steer_len / 2.0), material="grey")]))
            joints.append(Joint(f"{steer}_joint", "revolute", parent, steer,
                                tuple(top - origin), axis=(0.0, 0.0, 1.0),
                                lower=-p["steer_limit"], upper=p["steer_limit"],
                                effort=50.0, velocity=1.0))
            wheel = f"{side}_{pos}_wheel"
            links.append(_wheel(wheel, r, p["wheel_width"], wheel_mass, material="grey"))
            joints.append(Joint(f"{wheel}_joint", "continuous", steer, wheel,
                                (0.0, 0.0, -steer_len), effort=100.0, velocity=5.0))
            links.append(_rotor(wheel))
            joints.append(_rotor_joint(wheel, steer, (0.0, 0.0, -steer_len)))
        wheel = f"{side}_middle_wheel"
        links.append(_wheel(wheel, r, p["wheel_width"], wheel_mass, material="grey"))
        joints.append(Joint(f"{wheel}_joint", "continuous", f"{side}_bogie", wheel,
                            tuple(m_rel), effort=100.0, velocity=5.0))
        links.append(_rotor(wheel))
        joints.append(_rotor_joint(wheel, f"{side}_bogie", tuple(m_rel)))
    extra = (" With prismatic slides on the rockers' front arms (actuated wheelbase, +-"
             f"{q['slide_stroke']:g} m)." if slides else "")
    return links, joints, ("MER-class rocker-bogie rover, 175.0 kg; the rocker differential is a "
                           "JOINT_GEAR constraint added at load (wtim_gym.sim.rover_assets)."
                           + extra)


def mer_inch() -> tuple[list[Link], list[Joint], str]:
    return mer(slides=True)


#: 8WD skid-steer UGV. Wheels: the paper's Table VI (r 0.25 m, b 0.246 m). Everything else is an
#: assumption for a ~500 kg 8x8 skid-steer vehicle (no suspension, rigid axles): 4 axles 0.65 m
#: apart (wheelbase 1.95 m), track 1.20 m, 10 kg wheels, 420 kg chassis, 0.25 m ground clearance.
UGV8 = dict(
    wheel_radius=0.25, wheel_width=0.246, wheel_mass=10.0,
    axle_x=(0.975, 0.325, -0.325, -0.975), track=1.20,
    chassis_mass=420.0, chassis_size=(2.30, 0.90, 0.50), ground_clearance=0.25,
)


def ugv8() -> tuple[list[Link], list[Joint], str]:
    p = UGV8
    r = p["wheel_radius"]
    lx, ly, lz = p["chassis_size"]
    cz = p["ground_clearance"] - r + lz / 2.0
    links = [Link("base_link", [Solid("box", (lx, ly, lz), p["chassis_mass"], (0.0, 0.0, cz),
                                      collision=True, material="olive")])]
    joints = []
    hy = p["track"] / 2.0
    for i, x in enumerate(p["axle_x"], start=1):
        for side, sy in (("left", 1.0), ("right", -1.0)):
            name = f"wheel_{i}_{side}"
            links.append(_wheel(name, r, p["wheel_width"], p["wheel_mass"]))
            joints.append(Joint(f"{name}_joint", "continuous", "base_link", name,
                                (x, sy * hy, 0.0), effort=500.0, velocity=30.0))
    return links, joints, "8WD skid-steer UGV, 500.0 kg (see configs/rovers/ugv8.yaml)."


ROVER_BUILDERS = {"husky": husky, "mer": mer, "mer_inch": mer_inch, "ugv8": ugv8}


def generate(name: str) -> str:
    links, joints, comment = ROVER_BUILDERS[name]()
    return build_urdf(name, links, joints, comment)


def main(out_dir: str | None = None) -> None:
    target = Path(out_dir) if out_dir else Path(__file__).resolve().parent / "rovers"
    target.mkdir(parents=True, exist_ok=True)
    for name in ROVER_BUILDERS:
        (target / f"{name}.urdf").write_text(generate(name), encoding="utf-8")
        print(f"wrote {target / (name + '.urdf')}")


if __name__ == "__main__":
    main()
