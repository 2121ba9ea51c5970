"""URDF of the Stanford arm generated from the DH table in :mod:`stanford_arm_sim.dh`.

Each DH row ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` becomes a moving joint about (or
along) z of frame i-1 followed by a fixed joint carrying ``Tz(d) Tx(a) Rx(alpha)``
for a revolute joint (``Tz(d)`` is the motion of a prismatic one and ``Rz(theta)``
its fixed origin). Link ``link_i`` is therefore exactly DH frame i, so its COM and
inertia are written as the table gives them, and a joint vector means the same
pose here as in any DH-based tool.
"""
from __future__ import annotations

from .dh import ARM_JOINTS, STANFORD_DH, check_joint_count

# Effort limits (N m, N) are not in the published data; these are the
# saturation levels of the simulated amplifiers, chosen well above the loads of
# the Chapter 3 motions so that saturation is an event worth counting.
DEFAULT_EFFORT_LIMITS = (200.0, 200.0, 400.0, 20.0, 20.0, 20.0)
DEFAULT_VELOCITY_LIMITS = (6.0, 6.0, 3.0, 8.0, 8.0, 8.0)


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> str:
    return ('<origin xyz="{:.17g} {:.17g} {:.17g}" rpy="{:.17g} {:.17g} {:.17g}"/>'
            .format(*xyz, *rpy))


# Visual geometry only (Foxglove, RViz); dynamics use the inertials alone.
VISUAL_RADIUS = 0.05


def _visual(xyz, geometry: str) -> list[str]:
    return ['    <visual>', f'      {_origin(xyz)}', f'      <geometry>{geometry}</geometry>', '    </visual>']


def _moving_link(name: str, link) -> list[str]:
    """The link a revolute joint moves, before its DH offset: a cylinder along z over the
    offset d (the column of joint 1, the shoulder of joint 2), a sphere where d is 0."""
    if link.kind != "revolute":
        return [f'  <link name="{name}"/>']
    if link.d:
        shape = f'<cylinder radius="{VISUAL_RADIUS:.17g}" length="{abs(link.d):.17g}"/>'
        return [f'  <link name="{name}">', *_visual((0.0, 0.0, link.d / 2), shape), '  </link>']
    return [f'  <link name="{name}">', *_visual((0.0, 0.0, 0.0), f'<sphere radius="{VISUAL_RADIUS:.17g}"/>'),
            '  </link>']


def stanford_arm_urdf(joints: int = len(ARM_JOINTS), effort_limits=DEFAULT_EFFORT_LIMITS) -> str:
    """URDF text of the first ``joints`` joints of the Stanford arm."""
    check_joint_count(joints)
    out = ['<?xml version="1.0"?>', '<robot name="stanford_arm">', '  <link name="base_link"/>']
    parent = "base_link"
    for i, link in enumerate(STANFORD_DH[:joints], start=1):
        moving = f"link_{i}_joint"
        if link.kind == "revolute":
            joint_origin = _origin()
            # URDF applies xyz before rpy: Trans(a, 0, d) Rx(alpha) = Tz(d) Tx(a) Rx(alpha).
            fixed = _origin((link.a, 0.0, link.d), (link.alpha, 0.0, 0.0))
        else:
            joint_origin = _origin(rpy=(0.0, 0.0, link.theta))
            fixed = _origin((link.a, 0.0, 0.0), (link.alpha, 0.0, 0.0))
        out += [
            f'  <joint name="{link.name}" type="{link.kind}">',
            f'    <parent link="{parent}"/>', f'    <child link="{moving}"/>',
            f'    {joint_origin}', '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{link.lower:.17g}" upper="{link.upper:.17g}" '
            f'effort="{effort_limits[i - 1]:.17g}" velocity="{DEFAULT_VELOCITY_LIMITS[i - 1]:.17g}"/>',
            '    <dynamics damping="0" friction="0"/>',
            '  </joint>',
            *_moving_link(moving, link),
            f'  <joint name="link_{i}_dh_offset" type="fixed">',
            f'    <parent link="{moving}"/>', f'    <child link="link_{i}"/>', f'    {fixed}',
            '  </joint>',
            f'  <link name="link_{i}">', '    <inertial>',
            f'      {_origin(link.com)}', f'      <mass value="{link.mass:.17g}"/>',
            '      <inertia ixx="{:.17g}" ixy="0" ixz="0" iyy="{:.17g}" iyz="0" izz="{:.17g}"/>'.format(*link.inertia),
            '    </inertial>',
            # The boom of a prismatic joint: its full travel, behind the tip (frame i's origin).
            *(_visual((0.0, 0.0, -link.upper / 2),
                      f'<cylinder radius="{0.8 * VISUAL_RADIUS:.17g}" length="{link.upper:.17g}"/>')
              if link.kind == "prismatic" else []),
            '  </link>',
        ]
        parent = f"link_{i}"
    out.append("</robot>")
    return "\n".join(out) + "\n"


# The shipped copy, installed under share/nn_arm_control/urdf/ (test/plant/test_urdf_file.py
# checks that it equals the generator's output).
URDF_FILE = "urdf/stanford_arm.urdf"


def main(argv=None) -> int:
    """``python -m stanford_arm_sim.urdf [--check] [--out FILE]``: write (or check) the shipped URDF."""
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser(prog="python -m stanford_arm_sim.urdf", description=main.__doc__)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / URDF_FILE),
                    help="file to write (default: the repository's urdf/stanford_arm.urdf)")
    ap.add_argument("--check", action="store_true", help="exit 1 if the file differs from the generator's output")
    args = ap.parse_args(argv)
    text, path = stanford_arm_urdf(3), Path(args.out)
    if args.check:
        same = path.is_file() and path.read_text() == text
        print(f"{path}: {'up to date' if same else 'differs from stanford_arm_urdf(3)'}")
        return 0 if same else 1
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
