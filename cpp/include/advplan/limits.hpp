#pragma once

#include <cstdint>

/// What advplan's readers accept from a file. Every file a user hands over is untrusted: beyond these
/// sizes, counts and depths a reader stops with an Error naming the file, the limit and the value,
/// before the work (or the memory, or the stack) grows with the input. Each is far above what a real
/// robot or network needs (docs/bad-inputs.md lists them with their tests); Python sees them as
/// advplan.LIMITS.
namespace advplan::limits {

/// URDF and SRDF text, from a file or a string. The largest description in ../shared/data/robots
/// is 20 kB; 64 MiB is a robot of half a million links.
inline constexpr std::uint64_t kDescriptionBytes = std::uint64_t{64} << 20;
/// XML elements nested deeper than this are refused before TinyXML, whose parser recurses once per
/// level: a URDF of 200,000 nested elements (1.2 MB) overflowed the stack.
inline constexpr int kXmlDepth = 64;
/// <link> elements in a URDF (joints are one fewer in a tree). The self-collision matrix grows with
/// the square of the links.
inline constexpr int kLinks = 4096;
/// <disable_collisions> entries in an SRDF (the Panda's has 31; the PR2's, among the largest, about 1,500).
inline constexpr int kSrdfPairs = 1 << 16;
/// A mesh file assimp reads (its importers allocate what the file claims).
inline constexpr std::uint64_t kMeshBytes = std::uint64_t{256} << 20;
/// Vertices and triangles of one mesh, after triangulation, summed over its parts.
inline constexpr std::int64_t kMeshVertices = std::int64_t{1} << 24;
inline constexpr std::int64_t kMeshTriangles = std::int64_t{1} << 24;
/// Depth of a mesh file's node tree (walked recursively).
inline constexpr int kMeshNodeDepth = 64;
/// A safetensors weights file: advplan's networks take tens of kilobytes.
inline constexpr std::uint64_t kWeightBytes = std::uint64_t{256} << 20;

}  // namespace advplan::limits
