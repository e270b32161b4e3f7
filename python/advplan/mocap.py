"""Readers for the CMU motion capture database: ASF/AMC (the original) and BVH (the cgspeed
conversion), with forward kinematics to joint positions in metres.

Both formats are in CMU length units: 1 unit = (1 / 0.45) inch = 0.056444 m (CMU FAQ; ASF
`:units length 0.45`). Y is up. Bad files raise MocapError naming the file and the line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

INCH = 0.0254
#: What the readers accept (docs/bad-inputs.md): beyond these a MocapError names the file, the line
#: and the limit, before the work grows with the input. The CMU database's largest file is about
#: 10 MB, its skeletons have 31 bones (38 BVH joints) at most 8 levels deep, its rates 60–120 Hz.
LIMITS = {"file_bytes": 256 << 20, "joints": 256, "depth": 64, "frame_rate_hz": (1.0, 10_000.0)}


class MocapError(ValueError):
    """A motion capture file that cannot be read; the message names the file and the line."""


def _fail(path: Path, line: int, message: str) -> MocapError:
    return MocapError(f"{path}:{line}: {message}")


def _read_lines(path: Path, kind: str) -> list[str]:
    """The file's lines, numbered as an editor numbers them (only \\n ends a line; a \\r before it
    is dropped). Text that is not UTF-8 is a MocapError naming the line of the first bad byte."""
    try:
        size = path.stat().st_size
        if size > LIMITS["file_bytes"]:
            raise _fail(path, 1, f"the {kind} file is {size} bytes, more than the {LIMITS['file_bytes'] >> 20} MiB "
                                 "a motion file may take")
        data = path.read_bytes()
    except OSError as error:
        raise FileNotFoundError(f"cannot read {kind} file {path}: {error}") from error
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise _fail(path, data[:error.start].count(b"\n") + 1, f"not a {kind} text file (byte {error.start} is not UTF-8)") from None
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [line.removesuffix("\r") for line in lines]


def _euler(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices (N, 3, 3) = R_order[0] · R_order[1] · R_order[2] for angles (N, 3) in degrees."""
    angles = np.radians(angles_deg)
    out = np.broadcast_to(np.eye(3), (len(angles), 3, 3)).copy()
    for k, axis in enumerate(order):
        c, s = np.cos(angles[:, k]), np.sin(angles[:, k])
        r = np.zeros((len(angles), 3, 3))
        i = "XYZ".index(axis)
        j, l = (i + 1) % 3, (i + 2) % 3
        r[:, i, i] = 1
        r[:, j, j], r[:, j, l], r[:, l, j], r[:, l, l] = c, -s, s, c
        out = out @ r
    return out


# ---------------------------------------------------------------- BVH
@dataclass
class BvhMotion:
    path: Path
    joints: list[str]
    parents: list[int]            #: -1 for the root
    offsets: np.ndarray           #: (J, 3), CMU units
    channels: list[list[str]]     #: per joint, e.g. ["Zrotation", "Yrotation", "Xrotation"]
    frames: np.ndarray            #: (N, C) channel values, degrees and CMU units
    frame_time: float             #: seconds
    unit_m: float = (1 / 0.45) * INCH

    def transforms(self, joints: list[str] | None = None, *, skip_tpose: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, J, 3) in metres and rotations (N, J, 3, 3) of `joints` (default all), world
        frame (Y up). The cgspeed files start with an added T-pose frame, skipped by default."""
        frames = self.frames[1:] if skip_tpose else self.frames
        n = len(frames)
        wanted = joints or self.joints
        missing = [name for name in wanted if name not in self.joints]
        if missing:
            raise KeyError(f"{self.path}: no joints {missing}")
        rotation = [None] * len(self.joints)
        position = [None] * len(self.joints)
        # Only the wanted joints and their ancestors (a parent is always defined before its children).
        needed = set()
        for name in wanted:
            j = self.joints.index(name)
            while j >= 0 and j not in needed:
                needed.add(j)
                j = self.parents[j]
        column = 0
        for j, names in enumerate(self.channels):
            values = frames[:, column:column + len(names)]
            column += len(names)
            if j not in needed:
                continue
            translation = np.zeros((n, 3))
            rot_axes, rot_values = "", []
            for name, value in zip(names, values.T):
                if name.endswith("position"):
                    translation[:, "XYZ".index(name[0])] = value
                else:
                    rot_axes += name[0]
                    rot_values.append(value)
            local = _euler(np.stack(rot_values, axis=1), rot_axes) if rot_axes else np.broadcast_to(np.eye(3), (n, 3, 3))
            p = self.parents[j]
            if p < 0:
                position[j] = translation + self.offsets[j]
                rotation[j] = local
            else:
                position[j] = position[p] + np.einsum("nij,j->ni", rotation[p], self.offsets[j]) + translation
                rotation[j] = rotation[p] @ local
        index = [self.joints.index(name) for name in wanted]
        return (np.stack([position[i] for i in index], axis=1) * self.unit_m,
                np.stack([rotation[i] for i in index], axis=1))

    def positions(self, joints: list[str] | None = None, *, skip_tpose: bool = True) -> np.ndarray:
        """Joint positions (N, len(joints), 3) in metres, world frame (Y up); see transforms."""
        return self.transforms(joints, skip_tpose=skip_tpose)[0]


def read_bvh(path: str | Path) -> BvhMotion:
    path = Path(path)
    lines = _read_lines(path, "BVH")
    joints: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[list[str]] = []
    stack: list[int] = []
    pending = -1  # the joint whose { is expected next; -2 for an End Site
    end_site_depth = 0
    i = 0
    if not lines or lines[0].strip() != "HIERARCHY":
        raise _fail(path, 1, "expected 'HIERARCHY'")
    for i in range(1, len(lines)):
        words = lines[i].split()
        if not words:
            continue
        key = words[0]
        if key in ("ROOT", "JOINT"):
            if len(words) != 2:
                raise _fail(path, i + 1, f"{key} needs one name")
            if key == "ROOT" and joints:
                raise _fail(path, i + 1, "a second ROOT")
            if key == "JOINT" and (not stack or end_site_depth or pending != -1):
                raise _fail(path, i + 1, "JOINT outside a joint's braces")
            if words[1] in joints:
                raise _fail(path, i + 1, f"joint {words[1]!r} defined twice")
            if len(joints) == LIMITS["joints"]:
                raise _fail(path, i + 1, f"more than {LIMITS['joints']} joints")
            joints.append(words[1])
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append([])
            pending = len(joints) - 1
        elif key == "End":
            if not stack or end_site_depth or pending != -1:
                raise _fail(path, i + 1, "End Site outside a joint's braces")
            pending = -2
        elif key == "{":
            if pending == -2:
                end_site_depth += 1
            elif pending >= 0:
                if len(stack) == LIMITS["depth"]:
                    raise _fail(path, i + 1, f"joints nest deeper than {LIMITS['depth']} levels")
                stack.append(pending)
            else:
                raise _fail(path, i + 1, "'{' without a joint")
            pending = -1
        elif key == "}":
            if end_site_depth:
                end_site_depth -= 1
            elif stack:
                stack.pop()
            else:
                raise _fail(path, i + 1, "unbalanced '}'")
        elif key in ("OFFSET", "CHANNELS") and (pending != -1 or not (stack or end_site_depth)):
            raise _fail(path, i + 1, f"{key} outside a joint's braces")
        elif key == "OFFSET":
            try:
                values = [float(v) for v in words[1:]]
            except ValueError as error:
                raise _fail(path, i + 1, f"OFFSET: {error}") from error
            if len(values) != 3 or not np.all(np.isfinite(values)):
                raise _fail(path, i + 1, f"OFFSET needs 3 finite numbers, got {words[1:]}")
            if not end_site_depth:
                offsets[stack[-1]] = values
        elif key == "CHANNELS":
            valid = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"}
            try:
                count = int(words[1])
            except (IndexError, ValueError) as error:
                raise _fail(path, i + 1, "CHANNELS needs a count") from error
            names = words[2:]
            if len(names) != count or not set(names) <= valid or len(set(names)) != len(names):
                raise _fail(path, i + 1, f"CHANNELS: expected {count} distinct of {sorted(valid)}, got {names}")
            if end_site_depth:
                raise _fail(path, i + 1, "CHANNELS in an End Site")
            channels[stack[-1]] = names
        elif key == "MOTION":
            break
        else:
            raise _fail(path, i + 1, f"unexpected {key!r} in the hierarchy")
    else:
        raise _fail(path, len(lines), "no MOTION section (truncated?)")
    if stack or end_site_depth or pending != -1:
        raise _fail(path, i + 1, "the hierarchy's braces do not close")
    if not joints:
        raise _fail(path, i + 1, "no ROOT in the hierarchy")
    try:
        n_frames = int(lines[i + 1].split(":")[1])
        frame_time = float(lines[i + 2].split(":")[1])
    except (IndexError, ValueError) as error:
        raise _fail(path, i + 2, "expected 'Frames: N' and 'Frame Time: T' after MOTION") from error
    slowest, fastest = LIMITS["frame_rate_hz"]
    if not (np.isfinite(frame_time) and 1 / fastest <= frame_time <= 1 / slowest) or n_frames < 0:
        raise _fail(path, i + 3, f"Frames must be ≥ 0 and Frame Time within [1/{fastest:g}, 1/{slowest:g}] s, "
                                 f"got {n_frames} and {frame_time}")
    width = sum(len(c) for c in channels)
    rows = [(number, line) for number, line in enumerate(lines[i + 3:], start=i + 4) if line.strip()]
    if len(rows) != n_frames:
        raise _fail(path, i + 2, f"'Frames: {n_frames}' but the file holds {len(rows)} frame lines (truncated?)")
    parsed = []
    for number, line in rows:
        try:
            values = np.array(line.split(), dtype=float)
        except ValueError as error:
            raise _fail(path, number, f"not a number: {error}") from error
        if len(values) != width:
            raise _fail(path, number, f"frame has {len(values)} values, the hierarchy has {width} channels")
        parsed.append(values)
    frames = np.array(parsed) if parsed else np.zeros((0, width))
    if not np.isfinite(frames).all():
        k = int(np.argwhere(~np.isfinite(frames))[0, 0])
        raise _fail(path, rows[k][0], "NaN or infinity in a frame")
    return BvhMotion(path, joints, parents, np.array(offsets), channels, frames, frame_time)


# ---------------------------------------------------------------- ASF / AMC
@dataclass
class AsfBone:
    name: str
    direction: np.ndarray          #: unit vector, world frame, rest pose
    length: float                  #: CMU units
    axis: np.ndarray               #: degrees
    axis_order: str
    dof: list[str] = field(default_factory=list)


@dataclass
class AsfSkeleton:
    path: Path
    bones: dict[str, AsfBone]
    children: dict[str, list[str]]
    length_unit: float             #: ASF `:units length`
    root_order: list[str]

    @property
    def unit_m(self) -> float:
        return (1.0 / self.length_unit) * INCH


ROOT_ORDER = ("TX", "TY", "TZ", "RX", "RY", "RZ")


def _finite(path: Path, number: int, words: list[str], count: int, what: str) -> list[float]:
    values = [float(v) for v in words]
    if len(values) != count or not np.all(np.isfinite(values)):
        raise _fail(path, number, f"{what} needs {count} finite numbers, got {words}")
    return values


def read_asf(path: str | Path) -> AsfSkeleton:
    path = Path(path)
    lines = _read_lines(path, "ASF")
    bones: dict[str, AsfBone] = {}
    children: dict[str, list[str]] = {}
    length_unit, root_order, section, bone = 1.0, list(ROOT_ORDER), "", None
    for number, raw in enumerate(lines, start=1):
        words = raw.split("#")[0].split()
        if not words:
            continue
        if words[0].startswith(":"):
            section = words[0]
            continue
        try:
            if section == ":units" and words[0] == "length":
                length_unit = float(words[1])
                if not (np.isfinite(length_unit) and length_unit > 0):
                    raise _fail(path, number, f"length unit must be positive and finite, got {words[1]}")
            elif section == ":root" and words[0] == "order":
                root_order = [w.upper() for w in words[1:]]
                if sorted(root_order) != sorted(ROOT_ORDER):
                    raise _fail(path, number, f"root order must list {' '.join(ROOT_ORDER)} once each, got {words[1:]}")
            elif section == ":bonedata":
                if words[0] == "begin":
                    if bone is not None:
                        raise _fail(path, number, "'begin' inside a bone (a missing 'end')")
                    bone = {"dof": []}
                elif words[0] == "end":
                    if bone is None:
                        raise _fail(path, number, "'end' without 'begin'")
                    b = AsfBone(bone["name"], np.array(bone["direction"]), bone["length"], np.array(bone["axis"]),
                                bone["axis_order"], bone["dof"])
                    if b.name in bones or b.name == "root":
                        raise _fail(path, number, f"bone {b.name!r} defined twice")
                    if len(bones) == LIMITS["joints"]:
                        raise _fail(path, number, f"more than {LIMITS['joints']} bones")
                    bones[b.name] = b
                    bone = None
                elif bone is not None and words[0] == "name":
                    bone["name"] = words[1]
                elif bone is not None and words[0] == "direction":
                    bone["direction"] = _finite(path, number, words[1:4], 3, "direction")
                elif bone is not None and words[0] == "length":
                    bone["length"] = _finite(path, number, words[1:2], 1, "length")[0]
                elif bone is not None and words[0] == "axis":
                    bone["axis"], bone["axis_order"] = _finite(path, number, words[1:4], 3, "axis"), words[4].upper()
                    if sorted(bone["axis_order"]) != ["X", "Y", "Z"]:
                        raise _fail(path, number, f"axis order must be a permutation of XYZ, got {words[4]!r}")
                elif bone is not None and words[0] == "dof":
                    bone["dof"] = [w.lower() for w in words[1:]]
                    unsupported = [d for d in bone["dof"] if d not in ("rx", "ry", "rz")]
                    if unsupported or len(set(bone["dof"])) != len(bone["dof"]):
                        raise _fail(path, number, f"dof must be distinct rx, ry, rz (translations and length are not "
                                                  f"supported), got {words[1:]}")
            elif section == ":hierarchy" and words[0] not in ("begin", "end"):
                if words[0] in children:
                    raise _fail(path, number, f"{words[0]!r} has a second line of children in the hierarchy")
                children[words[0]] = words[1:]
        except (IndexError, ValueError, KeyError) as error:
            if isinstance(error, MocapError):
                raise
            raise _fail(path, number, f"malformed {section} entry: {raw.strip()!r} ({error!r})") from error
    if bone is not None:
        raise _fail(path, len(lines), "the last bone has no 'end' (truncated?)")
    for parent, kids in children.items():
        for name in [parent, *kids]:
            if name != "root" and name not in bones:
                raise _fail(path, len(lines), f"the hierarchy names an unknown bone {name!r}")
    # A tree from the root: no bone with two parents, no cycle (forward kinematics walks it).
    seen, stack = {"root"}, [("root", 0)]
    while stack:
        parent, depth = stack.pop()
        for kid in children.get(parent, []):
            if kid in seen:
                raise _fail(path, len(lines), f"the hierarchy reaches bone {kid!r} twice (two parents or a cycle)")
            if depth == LIMITS["depth"]:
                raise _fail(path, len(lines), f"the hierarchy nests bones deeper than {LIMITS['depth']} levels (at {kid!r})")
            seen.add(kid)
            stack.append((kid, depth + 1))
    return AsfSkeleton(path, bones, children, length_unit, root_order)


@dataclass
class AmcMotion:
    path: Path
    frames: dict[str, np.ndarray]   #: bone → (N, len(dof)) values; root → (N, 6)


def read_amc(path: str | Path, skeleton: AsfSkeleton) -> AmcMotion:
    path = Path(path)
    lines = _read_lines(path, "AMC")
    values: dict[str, list[list[float]]] = {}
    frame_count = 0
    for number, raw in enumerate(lines, start=1):
        words = raw.split()
        if not words or words[0].startswith(("#", ":")):
            continue
        if len(words) == 1 and words[0].isdigit():
            frame_count += 1
            continue
        name = words[0]
        expected = 6 if name == "root" else len(skeleton.bones[name].dof) if name in skeleton.bones else None
        if expected is None:
            raise _fail(path, number, f"unknown bone {name!r} (not in {skeleton.path.name})")
        try:
            numbers = [float(v) for v in words[1:]]
        except ValueError as error:
            raise _fail(path, number, f"bone {name!r}: {error}") from error
        if len(numbers) != expected:
            raise _fail(path, number, f"bone {name!r} has {len(numbers)} values, its dof needs {expected}")
        if not np.all(np.isfinite(numbers)):
            raise _fail(path, number, f"bone {name!r}: NaN or infinity")
        values.setdefault(name, []).append(numbers)
    if frame_count == 0 or "root" not in values:
        raise _fail(path, max(1, len(lines)), "no frames with root values (not an AMC motion, or truncated)")
    for name, rows in values.items():
        if len(rows) != frame_count:
            raise _fail(path, len(lines), f"bone {name!r} appears in {len(rows)} of {frame_count} frames (truncated?)")
    return AmcMotion(path, {name: np.array(rows) for name, rows in values.items()})


def amc_transforms(skeleton: AsfSkeleton, motion: AmcMotion, bones: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Start positions (N, len(bones), 3) in metres and global rotations (N, len(bones), 3, 3) of
    `bones`; "<bone>:end" gives the bone's end (and its rotation). Per bone: C from `axis`, M from the
    frame's dof values (missing ones 0), R = R_parent · C · M · C⁻¹, end = start + length · R · direction."""
    root = motion.frames["root"]
    n = len(root)
    order = skeleton.root_order
    translation = np.stack([root[:, order.index(a)] for a in ("TX", "TY", "TZ")], axis=1)
    root_rotation = _euler(np.stack([root[:, order.index(a)] for a in ("RZ", "RY", "RX")], axis=1), "ZYX")
    start: dict[str, np.ndarray] = {"root": translation}
    end: dict[str, np.ndarray] = {"root": translation}
    rotation: dict[str, np.ndarray] = {"root": root_rotation}

    def visit(parent: str) -> None:  # recursion as deep as the hierarchy: read_asf bounds it (LIMITS["depth"])
        for name in skeleton.children.get(parent, []):
            bone = skeleton.bones[name]
            c = _euler(bone.axis[None][:, ::-1], bone.axis_order[::-1])[0]  # Rz · Ry · Rx for "XYZ"
            dof = motion.frames.get(name)
            angles = np.zeros((n, 3))
            if dof is not None:
                for k, d in enumerate(bone.dof):
                    angles[:, "xyz".index(d[1])] = dof[:, k]
            m = _euler(angles[:, ::-1], "ZYX")
            rotation[name] = rotation[parent] @ c @ m @ c.T
            start[name] = end[parent]
            end[name] = start[name] + bone.length * np.einsum("nij,j->ni", rotation[name], bone.direction)
            visit(name)

    visit("root")
    positions, rotations = [], []
    for name in bones:
        bone, _, which = name.partition(":")
        table = end if which == "end" else start
        if bone not in table:
            raise KeyError(f"{skeleton.path}: no bone {bone!r}")
        positions.append(table[bone])
        rotations.append(rotation[bone])
    return np.stack(positions, axis=1) * skeleton.unit_m, np.stack(rotations, axis=1)


def amc_positions(skeleton: AsfSkeleton, motion: AmcMotion, bones: list[str]) -> np.ndarray:
    """Start positions of `bones` (N, len(bones), 3) in metres; see amc_transforms."""
    return amc_transforms(skeleton, motion, bones)[0]
