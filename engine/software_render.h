// A small CPU rasterizer (z-buffer, Lambert shading, orthographic camera) for pictures of
// meshes without a GPU or a display: corpus previews in the docs and in reports.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // width * height * 3, rows top to bottom
};

struct RenderItem {
  const std::vector<Vec3>* V = nullptr;  // #V positions
  const std::vector<std::vector<int>>* F = nullptr;
  Vec3 color{0.8, 0.8, 0.8};  // linear RGB in [0, 1]
};

struct RenderView {
  double yaw_deg = 0;    // turn about +Y; 0 looks at the face from +Z
  double pitch_deg = 0;  // turn about the view's X
  Vec3 background{1, 1, 1};
};

// Renders `items` into a width x height image; the camera frames their joint bounds.
Image render_meshes(const std::vector<RenderItem>& items, int width, int height, const RenderView& view);

// Places images side by side in a grid (`columns` per row) on a background.
Image tile_images(const std::vector<Image>& tiles, int columns, const Vec3& background);

// PNG (8-bit RGB) through libpng, written atomically.
Status write_png(const std::filesystem::path& path, const Image& image);
// Reads a PNG as 8-bit RGB.
Result<Image> read_png(const std::filesystem::path& path);
// A PNG held in memory (`bytes`), to 8-bit RGB, alpha composited over white; `where` names it in
// errors.
Result<Image> decode_png(const std::string& bytes, const std::string& where);

}  // namespace facesculpt
