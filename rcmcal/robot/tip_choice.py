"""The default tip frame of a bare URDF: a link named like a tool frame, else the end of the
longest chain, never a finger or a frame behind a gripper's joints."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable

from rcmcal.errors import RobotModelError
from rcmcal.robot.urdf_joints import JointInfo, listed

#: Frame names a person would pick as the tip, most specific first (matched as name words).
TIP_WORDS = ("needle", "tcp", "tool", "ee", "end_effector", "eef", "flange", "tip")
#: Names containing these belong to a finger or jaw: never the tip, never an arm joint.
FINGER_PARTS = ("finger", "jaw", "claw", "thumb", "knuckle")
#: Joints named with these (or a finger part) belong to a hand or gripper, never to the arm;
#: links so named are tip candidates only when named like a tool frame too (``hand_tcp``).
GRIPPER_PARTS = FINGER_PARTS + ("gripper", "palm")
GRIPPER_WORDS = ("hand",)


def _words(name: str) -> list[str]:
    return [w for w in re.split(r"[^a-z0-9]+|(?<=[a-z])(?=[0-9])", name.lower()) if w]


def _has_word(name: str, words: Iterable[str]) -> str | None:
    lowered, parts = name.lower(), _words(name)
    for word in words:
        if word in parts or ("_" in word and word in lowered):
            return word
    return None


def gripper_like(name: str) -> bool:
    """Named like a part of a hand or gripper (``fr3_leftfinger``, ``gripper_joint``, ...)."""
    lowered = name.lower()
    return any(p in lowered for p in GRIPPER_PARTS) or _has_word(name, GRIPPER_WORDS) is not None


def gripper_joints(chain: Iterable[JointInfo]) -> list[str]:
    """The movable joints of ``chain`` named like hand or gripper joints."""
    return [j.name for j in chain if j.movable and gripper_like(j.name)]


def choose_tip(joints: list[JointInfo], root_link: str, source: str) -> tuple[str, str]:
    """The default tip frame of a bare URDF and the reason it was chosen.

    A link named like a tool frame (:data:`TIP_WORDS`, most specific word first, the deepest
    of one chain) not behind gripper joints and no finger part; else the end of the longest
    chain that passes no gripper joint and is no finger part (a gripper's base link is the
    tool). Equally plausible links on different branches are refused with the list. Equally plausible candidates on different branches
    are refused with the list.
    """
    parent_of = {j.child: j for j in joints}

    def chain(link: str) -> list[JointInfo]:
        out = []
        while link in parent_of:
            out.append(parent_of[link])
            link = parent_of[link].parent
        return out

    links = [root_link] + [j.child for j in joints]
    reachable = [link for link in links if not gripper_joints(chain(link))]
    tools = [link for link in reachable if not any(p in link.lower() for p in FINGER_PARTS)]
    for word in TIP_WORDS:
        named = [link for link in tools if _has_word(link, (word,))]
        if named:
            ends = [
                n for n in named if not any(n != m and n in _ancestors(m, chain) for m in named)
            ]
            if len(ends) > 1:
                raise RobotModelError(
                    f"{source}: several frames could be the tip ({listed(ends)}); choose one "
                    "as the tip frame"
                )
            return ends[0], f"named like a tool frame ({word!r})"
    depth = {link: (sum(j.movable for j in chain(link)), len(chain(link))) for link in tools}
    best = max(depth.values())
    ends = [link for link in tools if depth[link] == best]
    if len(ends) > 1:
        raise RobotModelError(
            f"{source}: several chains end {best[0]} movable joints from the root "
            f"({listed(ends)}); choose the tip frame"
        )
    tip = ends[0]
    skipped = sorted({g for link in links for g in gripper_joints(chain(link))})
    why = f"end of the longest chain ({best[0]} movable joints)"
    if skipped:
        why += f", avoiding gripper joints {listed(skipped, 3)}"
    return tip, why


def _ancestors(link: str, chain: Callable[[str], list[JointInfo]]) -> set[str]:
    return {j.parent for j in chain(link)}
