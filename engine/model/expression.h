// Expression shapes on the face topology (docs/design.md#expressions): ARKit-named offsets that a
// game engine blends over the neutral face, as morph targets.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct Expression {
  std::string name;         // ARKit name: jawOpen, eyeBlink_L, ... (_L the subject's left)
  std::vector<Vec3> delta;  // #V offsets at weight 1 (mm)
};

// The name of an expression's mirror image: X_L <-> X_R, mouthLeft <-> mouthRight,
// jawLeft <-> jawRight; empty for a shape that is its own mirror image (jawOpen, ...).
std::string mirror_name(const std::string& name);

// Makes each mirror pair exact mirror images: L = (L + M R o mirror) / 2, R = M L o mirror, with
// M the reflection x -> -x and mirror  #V the vertex at each vertex's mirrored position (an
// involution); with `singles`, also each shape S that is its own mirror image (a symmetric
// model's): S = (S + M S o mirror) / 2. Returns the largest change (mm): how far the shapes were
// from mirroring.
double symmetrize_pairs(std::vector<Expression>* expressions, const std::vector<int>& mirror, bool singles = false);

// The text form (docs/corpus.md#expressions): per expression a line "e NAME", then a line
// "d VERTEX DX DY DZ" (0-based, mm, 4 decimals) per vertex it moves by 1 um or more along an
// axis.
std::string expressions_text(const std::vector<Expression>& expressions, const std::string& header);

// Reads that form for a face of `vertex_count` vertices; errors name the file and the line.
Result<std::vector<Expression>> read_expressions(const std::filesystem::path& path, size_t vertex_count);

}  // namespace facesculpt
