"""Every reader's limits (advplan.LIMITS for the C++ readers, mocap.LIMITS, runs.LIMITS), tested at
the boundary: a file at the limit is read, one past it is refused with an error naming the file and
the limit — before the work, the memory or the stack grows with it (docs/bad-inputs.md)."""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

import advplan
from advplan import mocap, runs

LIMITS = advplan.LIMITS
ARM_URDF = advplan.data_dir() / "robots/human_arm/human_arm.urdf"


def sparse_file(path: Path, size: int) -> Path:
    """A file of `size` bytes that takes no disk: the size checks run before anything is read."""
    with path.open("wb") as handle:
        handle.truncate(size)
    return path


def chain_urdf(links: int, nesting: int = 0) -> str:
    """A chain of `links` links joined by one revolute joint and then fixed ones; the first link
    holds `nesting` levels of nested elements that URDF ignores (so its depth is nesting + 2)."""
    inner = "<extra>" * nesting + "</extra>" * nesting
    revolute = 'type="revolute"><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
    fixed = 'type="fixed">'
    parts = [f'<link name="l0">{inner}</link>']
    parts += [f'<link name="l{i}"/><joint name="j{i}" {revolute if i == 1 else fixed}'
              f'<parent link="l{i - 1}"/><child link="l{i}"/></joint>' for i in range(1, links)]
    return '<robot name="chain">' + "".join(parts) + "</robot>"


# ---- URDF and SRDF (C++) ----

def test_xml_nested_to_the_limit_loads_and_one_level_more_is_refused() -> None:
    # robot (1) > link (2) > nesting levels: the limit counts every element.
    advplan.RobotModel.from_urdf_string(chain_urdf(2, LIMITS["xml_depth"] - 2))
    with pytest.raises(advplan.Error, match=rf"<urdf string>:1: URDF elements nest deeper than {LIMITS['xml_depth']} levels"):
        advplan.RobotModel.from_urdf_string(chain_urdf(2, LIMITS["xml_depth"] - 1))


def test_a_deeply_nested_urdf_is_refused_instead_of_overflowing_the_stack(tmp_path: Path) -> None:
    # 200,000 levels, 1.2 MB: TinyXML's recursive parser overflowed the stack (a segmentation fault).
    path = tmp_path / "deep.urdf"
    path.write_text('<robot name="r">\n' + "<a>" * 200_000 + "</a>" * 200_000 + '<link name="x"/></robot>\n')
    with pytest.raises(advplan.Error, match=r"deep\.urdf:2: URDF elements nest deeper than"):
        advplan.RobotModel.from_urdf_file(str(path))


def test_depth_counting_skips_comments_cdata_declarations_and_quoted_brackets() -> None:
    hidden = "<a><b>" * LIMITS["xml_depth"]  # would be far too deep if it counted as markup
    xml = (f'<?xml version="1.0"?>\n<!-- {hidden} -->\n<robot name="r"><link name="l0"><extra note=" > / &lt;a&gt;"/>'
           f'<extra><![CDATA[{hidden}]]></extra></link>'
           '<link name="l1"/><joint name="j" type="revolute"><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" '
           'velocity="1"/><parent link="l0"/><child link="l1"/></joint></robot>')
    assert advplan.RobotModel.from_urdf_string(xml).link_names == ["l0", "l1"]


def test_links_up_to_the_limit_load_and_one_more_is_refused() -> None:
    assert len(advplan.RobotModel.from_urdf_string(chain_urdf(LIMITS["urdf_links"])).link_names) == LIMITS["urdf_links"]
    with pytest.raises(advplan.Error, match=rf"invalid URDF: more than {LIMITS['urdf_links']} links"):
        advplan.RobotModel.from_urdf_string(chain_urdf(LIMITS["urdf_links"] + 1))


def test_a_description_past_the_size_limit_is_refused_before_it_is_read(tmp_path: Path) -> None:
    limit = LIMITS["description_bytes"]
    with pytest.raises(advplan.Error, match=rf"URDF file '.*huge\.urdf' is {limit + 1} bytes, more than the 64 MiB"):
        advplan.RobotModel.from_urdf_file(str(sparse_file(tmp_path / "huge.urdf", limit + 1)))
    srdf = sparse_file(tmp_path / "huge.srdf", limit + 1)
    with pytest.raises(advplan.Error, match=r"huge\.srdf' is \d+ bytes, more than the 64 MiB"):
        advplan.RobotModel.from_urdf_file(str(ARM_URDF), srdf=str(srdf))
    # A string at the limit passes the size check (and fails as XML: NUL bytes); one byte more does not.
    with pytest.raises(advplan.Error, match="a NUL byte"):
        advplan.RobotModel.from_urdf_string("\0" * limit)
    with pytest.raises(advplan.Error, match=rf"URDF text is {limit + 1} bytes"):
        advplan.RobotModel.from_urdf_string(" " * (limit + 1))


def srdf_with_pairs(count: int) -> str:
    pairs = '<disable_collisions link1="shoulder" link2="elbow" reason="Adjacent"/>\n' * count
    return f'<robot name="human_arm">\n{pairs}</robot>\n'


def test_srdf_pairs_up_to_the_limit_load_and_one_more_is_refused(tmp_path: Path) -> None:
    srdf = tmp_path / "arm.srdf"
    srdf.write_text(srdf_with_pairs(LIMITS["srdf_pairs"]))
    advplan.RobotModel.from_urdf_file(str(ARM_URDF), srdf=str(srdf))
    srdf.write_text(srdf_with_pairs(LIMITS["srdf_pairs"] + 1))
    with pytest.raises(advplan.Error, match=rf"arm\.srdf:{LIMITS['srdf_pairs'] + 2}: more than {LIMITS['srdf_pairs']} <disable_collisions>"):
        advplan.RobotModel.from_urdf_file(str(ARM_URDF), srdf=str(srdf))


# ---- meshes (assimp, C++) ----

def collada(depth: int) -> str:
    """A COLLADA scene whose one triangle sits in a node tree `depth` nodes deep (with assimp's root)."""
    nodes = "".join(f'<node id="n{i}">' for i in range(depth - 1))
    nodes += '<instance_geometry url="#g"/>' + "</node>" * (depth - 1)
    return f"""<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<library_geometries><geometry id="g"><mesh>
<source id="p"><float_array id="pa" count="9">0 0 0 1 0 0 0 1 0</float_array>
<technique_common><accessor source="#pa" count="3" stride="3"><param name="X" type="float"/><param name="Y" type="float"/>
<param name="Z" type="float"/></accessor></technique_common></source>
<vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
<triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
</mesh></geometry></library_geometries>
<library_visual_scenes><visual_scene id="s">{nodes}</visual_scene></library_visual_scenes>
<scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def test_a_mesh_node_tree_deeper_than_the_limit_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "tree.dae"
    depth = LIMITS["mesh_node_depth"]
    path.write_text(collada(depth))
    assert advplan.Shape.mesh_file(str(path)) is not None
    path.write_text(collada(depth + 1))
    with pytest.raises(advplan.Error, match=rf"tree\.dae': its node tree is deeper than {depth} levels"):
        advplan.Shape.mesh_file(str(path))


def test_a_mesh_past_the_size_limit_is_refused_before_assimp_reads_it(tmp_path: Path) -> None:
    path = sparse_file(tmp_path / "huge.stl", LIMITS["mesh_bytes"] + 1)
    with pytest.raises(advplan.Error, match=rf"mesh file '.*huge\.stl' is {LIMITS['mesh_bytes'] + 1} bytes, more than the 256 MiB"):
        advplan.Shape.mesh_file(str(path))


# ---- motion capture (Python) ----

def bvh(joints: int, nested: bool, frame_time: float = 1 / 120) -> str:
    """A BVH with `joints` joints, each the child of the one before (nested) or of the root."""
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 3 Zrotation Yrotation Xrotation"]
    closing = 1
    for j in range(1, joints):
        lines += [f"JOINT j{j}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Yrotation Xrotation"]
        if nested:
            closing += 1
        else:
            lines.append("}")
    lines += ["}"] * closing
    lines += ["MOTION", "Frames: 1", f"Frame Time: {frame_time!r}", " ".join(["0"] * 3 * joints)]
    return "\n".join(lines) + "\n"


def test_bvh_joints_and_depth_up_to_the_limits_load_and_past_them_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.bvh"
    path.write_text(bvh(mocap.LIMITS["joints"], nested=False))
    assert len(mocap.read_bvh(path).joints) == mocap.LIMITS["joints"]
    path.write_text(bvh(mocap.LIMITS["joints"] + 1, nested=False))
    with pytest.raises(mocap.MocapError, match=rf"m\.bvh:\d+: more than {mocap.LIMITS['joints']} joints"):
        mocap.read_bvh(path)
    path.write_text(bvh(mocap.LIMITS["depth"], nested=True))
    assert mocap.read_bvh(path).positions(skip_tpose=False).shape == (1, mocap.LIMITS["depth"], 3)
    path.write_text(bvh(mocap.LIMITS["depth"] + 1, nested=True))
    with pytest.raises(mocap.MocapError, match=rf"m\.bvh:\d+: joints nest deeper than {mocap.LIMITS['depth']} levels"):
        mocap.read_bvh(path)


def test_bvh_frame_times_within_the_rates_load_and_beyond_them_are_refused(tmp_path: Path) -> None:
    slowest, fastest = mocap.LIMITS["frame_rate_hz"]
    path = tmp_path / "m.bvh"
    for frame_time in (1 / fastest, 1 / slowest):
        path.write_text(bvh(2, nested=False, frame_time=frame_time))
        assert mocap.read_bvh(path).frame_time == frame_time
    for frame_time in (0.5 / fastest, 2 / slowest, 1e300):
        path.write_text(bvh(2, nested=False, frame_time=frame_time))
        with pytest.raises(mocap.MocapError, match=r"m\.bvh:\d+: Frames must be ≥ 0 and Frame Time within"):
            mocap.read_bvh(path)


def asf(bones: int, nested: bool) -> str:
    """An ASF with `bones` bones, each the child of the one before (nested) or of the root."""
    lines = [":version 1.10", ":name t", ":units", "  length 0.45", ":root", "  order TX TY TZ RX RY RZ", ":bonedata"]
    for b in range(bones):
        lines += ["  begin", f"    name b{b}", "    direction 0 1 0", "    length 1", "    axis 0 0 0 XYZ", "  end"]
    lines.append(":hierarchy")
    lines.append("  begin")
    if nested:
        lines += ["    root b0"] + [f"    b{b} b{b + 1}" for b in range(bones - 1)]
    else:
        lines.append("    root " + " ".join(f"b{b}" for b in range(bones)))
    lines.append("  end")
    return "\n".join(lines) + "\n"


def test_asf_bones_and_depth_up_to_the_limits_load_and_past_them_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.asf"
    for count, nested in ((mocap.LIMITS["joints"], False), (mocap.LIMITS["depth"], True)):
        path.write_text(asf(count, nested))
        assert len(mocap.read_asf(path).bones) == count
    path.write_text(asf(mocap.LIMITS["joints"] + 1, nested=False))
    with pytest.raises(mocap.MocapError, match=rf"s\.asf:\d+: more than {mocap.LIMITS['joints']} bones"):
        mocap.read_asf(path)
    path.write_text(asf(mocap.LIMITS["depth"] + 1, nested=True))
    with pytest.raises(mocap.MocapError, match=rf"s\.asf:\d+: the hierarchy nests bones deeper than {mocap.LIMITS['depth']}"):
        mocap.read_asf(path)


@pytest.mark.parametrize("kind", ["bvh", "asf", "amc"])
def test_motion_files_past_the_size_limit_are_refused_before_they_are_read(kind: str, tmp_path: Path) -> None:
    path = sparse_file(tmp_path / f"huge.{kind}", mocap.LIMITS["file_bytes"] + 1)
    reader = {"bvh": mocap.read_bvh, "asf": mocap.read_asf, "amc": lambda p: mocap.read_amc(p, None)}[kind]
    with pytest.raises(mocap.MocapError, match=rf"huge\.{kind}:1: the {kind.upper()} file is \d+ bytes, more than the 256 MiB"):
        reader(path)


# ---- run folders (Python) ----

def test_run_json_files_past_the_limit_or_not_json_are_refused_naming_the_file(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "metrics.json"
    path.write_text(json.dumps({"a": 1}))
    monkeypatch.setitem(runs.LIMITS, "json_bytes", path.stat().st_size)
    assert runs.read_json(path) == {"a": 1}
    path.write_text(json.dumps({"a": 10}))
    with pytest.raises(runs.RunFolderError, match=r"metrics\.json: 9 bytes, more than the 8 bytes"):
        runs.read_json(path)
    monkeypatch.undo()
    path.write_text('{"a": 1,\n "b": }')
    with pytest.raises(runs.RunFolderError, match=r"metrics\.json:2:7: not JSON"):
        runs.read_json(path)
    path.write_bytes(b'{"a": "\xff"}')
    with pytest.raises(runs.RunFolderError, match=r"metrics\.json: not UTF-8"):
        runs.read_json(path)


def test_run_npz_files_are_checked_before_they_are_trusted(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "paths.npz"
    paths = [np.zeros((3, 7)), np.ones((2, 7))]
    runs.save_paths(path, paths)
    with zipfile.ZipFile(path) as archive:
        unpacked = sum(m.file_size for m in archive.infolist())
    monkeypatch.setitem(runs.LIMITS, "npz_bytes", unpacked)
    assert [p.shape for p in runs.load_paths(path)] == [(3, 7), (2, 7)]
    monkeypatch.setitem(runs.LIMITS, "npz_bytes", unpacked - 1)
    with pytest.raises(runs.RunFolderError, match=rf"paths\.npz: {unpacked} bytes unpacked, more than the {unpacked - 1} bytes"):
        runs.load_paths(path)
    monkeypatch.undo()



@pytest.mark.parametrize(("arrays", "message"), [
    pytest.param({"states": np.zeros((5, 7)), "lengths": np.array([3, 3])}, "add up to 6, the file holds 5", id="lengths-do-not-add-up"),
    pytest.param({"states": np.zeros((5, 7)), "lengths": np.array([7, -2])}, "'lengths' must be whole numbers 0 … 5", id="negative"),
    pytest.param({"states": np.zeros((5, 7)), "lengths": np.array([2**62, 2**62, 5])}, "'lengths' must be whole numbers",
                 id="sum-would-wrap"),
    pytest.param({"states": np.zeros((5, 7)), "lengths": np.array([2.5, 2.5])}, "'lengths' must be whole numbers", id="floats"),
    pytest.param({"states": np.full((2, 7), np.nan), "lengths": np.array([2])}, "finite floating-point numbers", id="nan"),
    pytest.param({"states": np.zeros((2, 7))}, r"no \['lengths'\]", id="no-lengths"),
])
def test_run_npz_files_that_lie_about_their_paths_are_refused(arrays: dict, message: str, tmp_path: Path) -> None:
    path = tmp_path / "paths.npz"
    np.savez(path, **arrays)
    with pytest.raises(runs.RunFolderError, match=rf"paths\.npz: .*{message}"):
        runs.load_paths(path)


def test_run_npz_files_that_are_not_npz_or_hold_pickles_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "paths.npz"
    path.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(runs.RunFolderError, match=r"paths\.npz: not a readable npz file"):
        runs.load_paths(path)
    np.savez(path, states=np.array([object()], dtype=object), lengths=np.array([1]))
    with pytest.raises(runs.RunFolderError, match=r"paths\.npz: not a readable npz file"):  # pickles are never loaded
        runs.load_paths(path)


def test_folders_that_only_look_like_iterations_are_not_iterations(tmp_path: Path) -> None:
    for name in ("iteration_000", "iteration_abc", "iteration_", "iteration_1_old"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text("{}")
    assert runs.complete_iterations(tmp_path) == [0]
    assert os.path.isdir(tmp_path / "iteration_abc")
