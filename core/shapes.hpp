#pragma once
// Procedural closed genus-0 triangle meshes (outward, counter-clockwise faces): test inputs and
// the project's own defaults, needing no downloaded data.
#include "mesh.hpp"

namespace sm::shapes {

/// Regular octahedron, vertices at +-e_x, +-e_y, +-e_z (6 V, 8 F).
TriMesh octahedron();
/// Icosahedron subdivided `level` times (level 0: 12 V, 20 F; each level: F *= 4), on the unit sphere.
TriMesh icosphere(int level);
/// A closed tube of radius `radius` bent along a circular arc of `bend_angle` radians (centre-line
/// length `length`), capped at both ends; `segments` rings of `sides` vertices. Not star-shaped for
/// bend_angle > ~pi/2 or length >> radius.
TriMesh bent_tube(int segments, int sides, double length, double radius, double bend_angle);
/// A closed tube of radius `radius` (< 0.25) coiled `turns` times in the xy-plane around the z axis
/// along a spiral whose turns are 0.5 apart (distance 1 + u / 4 pi at angle u), capped; `rings`
/// rings of `sides` vertices. Eq. 7 folds it onto itself, and its Laplacian and Tutte maps crowd
/// its far end below double precision (an input no start of a single level can map).
TriMesh coiled_tube(int rings, int sides, double turns, double radius);
/// A sphere with `spikes` long thin spikes (each spike's tip at distance `spike_length` from the
/// centre), on an icosphere of the given subdivision level. Not star-shaped in the sense of eq. 7
/// being a valid map once spikes are long and thin.
TriMesh spiky_star(int level, int spikes, double spike_length);
/// An icosphere whose vertices are pushed along their normal by a smooth random field
/// (amplitude `amplitude`, deterministic for a seed): a star-shaped bumpy sphere.
TriMesh bumpy_sphere(int level, double amplitude, unsigned seed);

}  // namespace sm::shapes
