#include "software_render.h"

#include <png.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "atomic_output.h"

namespace facesculpt {

Image render_meshes(const std::vector<RenderItem>& items, int width, int height, const RenderView& view) {
  Image img{width, height, std::vector<uint8_t>(static_cast<size_t>(width) * height * 3)};
  for (int i = 0; i < width * height; ++i)
    for (int k = 0; k < 3; ++k) img.rgb[3 * i + k] = static_cast<uint8_t>(255 * view.background[k]);
  // Camera: rotate the world so that we look down -Z.
  Eigen::Matrix3d R = (Eigen::AngleAxisd(view.pitch_deg * M_PI / 180, Vec3::UnitX()) *
                       Eigen::AngleAxisd(-view.yaw_deg * M_PI / 180, Vec3::UnitY()))
                          .toRotationMatrix();
  Vec3 lo = Vec3::Constant(1e300), hi = -lo;
  for (const auto& it : items)
    for (const Vec3& p : *it.V) {
      Vec3 q = R * p;
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  const double scale = 0.92 * std::min(width / (hi.x() - lo.x()), height / (hi.y() - lo.y()));
  const Vec3 mid = (lo + hi) / 2;
  std::vector<double> depth(static_cast<size_t>(width) * height, -std::numeric_limits<double>::max());
  const Vec3 light = Vec3(0.3, 0.5, 1.0).normalized();
  for (const auto& it : items) {
    std::vector<Vec3> S(it.V->size());
    for (size_t v = 0; v < S.size(); ++v) {
      Vec3 q = R * (*it.V)[v] - mid;
      S[v] = Vec3(width / 2.0 + q.x() * scale, height / 2.0 - q.y() * scale, q.z());
    }
    std::vector<Vec3> N = vertex_normals(*it.V, *it.F);
    for (Vec3& n : N) n = R * n;
    for (const Triangle& t : triangulate(*it.F)) {
      const Vec3 &a = S[t.a], &b = S[t.b], &c = S[t.c];
      double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
      if (std::abs(area) < 1e-12) continue;
      int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
      int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
      int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
      int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          double px = x + 0.5, py = y + 0.5;
          double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
          double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
          double w2 = 1 - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          double z = w0 * a.z() + w1 * b.z() + w2 * c.z();
          size_t pix = static_cast<size_t>(y) * width + x;
          if (z <= depth[pix]) continue;
          depth[pix] = z;
          Vec3 n = (w0 * N[t.a] + w1 * N[t.b] + w2 * N[t.c]).normalized();
          // Two-sided Lambert plus ambient, then gamma for display.
          double shade = 0.25 + 0.75 * std::abs(n.dot(light));
          for (int k = 0; k < 3; ++k)
            img.rgb[3 * pix + k] =
                static_cast<uint8_t>(std::clamp(255 * std::pow(it.color[k] * shade, 1 / 2.2), 0.0, 255.0));
        }
    }
  }
  return img;
}

Image tile_images(const std::vector<Image>& tiles, int columns, const Vec3& background) {
  if (tiles.empty()) return {};
  int tw = tiles[0].width, th = tiles[0].height;
  int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
  Image out{tw * columns, th * rows, {}};
  out.rgb.resize(static_cast<size_t>(out.width) * out.height * 3);
  for (size_t i = 0; i < out.rgb.size(); ++i) out.rgb[i] = static_cast<uint8_t>(255 * background[i % 3]);
  for (size_t t = 0; t < tiles.size(); ++t) {
    int ox = static_cast<int>(t % columns) * tw, oy = static_cast<int>(t / columns) * th;
    for (int y = 0; y < std::min(th, tiles[t].height); ++y)
      std::copy_n(&tiles[t].rgb[static_cast<size_t>(y) * tiles[t].width * 3], std::min(tw, tiles[t].width) * 3,
                  &out.rgb[(static_cast<size_t>(oy + y) * out.width + ox) * 3]);
  }
  return out;
}

namespace {
void png_append(png_structp png, png_bytep data, png_size_t n) {
  auto* s = static_cast<std::string*>(png_get_io_ptr(png));
  s->append(reinterpret_cast<const char*>(data), n);
}
void png_noop_flush(png_structp) {}
}  // namespace

Status write_png(const std::filesystem::path& path, const Image& img) {
  std::string bytes;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) return fail("cannot write " + path.string() + ": libpng initialisation failed");
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return fail("cannot write " + path.string() + ": PNG encoding failed");
  }
  png_set_write_fn(png, &bytes, png_append, png_noop_flush);
  png_set_IHDR(png, info, img.width, img.height, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < img.height; ++y)
    png_write_row(png, const_cast<png_bytep>(&img.rgb[static_cast<size_t>(y) * img.width * 3]));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return write_file_atomic(path, bytes);
}

Result<Image> read_png(const std::filesystem::path& path) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return fail("cannot read " + path.string());
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    std::fclose(f);
    return fail("cannot read " + path.string() + ": libpng initialisation failed");
  }
  Image img;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(f);
    return fail(path.string() + ": not a readable PNG");
  }
  png_init_io(png, f);
  png_read_info(png, info);
  // Any PNG to 8-bit RGB.
  png_set_strip_16(png);
  png_set_palette_to_rgb(png);
  png_set_gray_to_rgb(png);
  png_set_strip_alpha(png);
  png_read_update_info(png, info);
  img.width = static_cast<int>(png_get_image_width(png, info));
  img.height = static_cast<int>(png_get_image_height(png, info));
  img.rgb.resize(static_cast<size_t>(img.width) * img.height * 3);
  for (int y = 0; y < img.height; ++y) png_read_row(png, &img.rgb[static_cast<size_t>(y) * img.width * 3], nullptr);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  std::fclose(f);
  return img;
}

Result<Image> decode_png(const std::string& bytes, const std::string& where) {
  png_image im{};
  im.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&im, bytes.data(), bytes.size()))
    return fail(where + ": not a readable PNG (" + im.message + ")");
  im.format = PNG_FORMAT_RGB;
  Image img;
  img.width = static_cast<int>(im.width);
  img.height = static_cast<int>(im.height);
  img.rgb.resize(PNG_IMAGE_SIZE(im));
  const png_color white{255, 255, 255};
  if (!png_image_finish_read(&im, &white, img.rgb.data(), 0, nullptr)) {
    const std::string why = im.message;
    png_image_free(&im);
    return fail(where + ": not a readable PNG (" + why + ")");
  }
  return img;
}

}  // namespace facesculpt
