// The model file: little-endian binary, "FSMODEL\0" magic, a format version, tagged sections
// with their byte sizes, and a CRC-32 of everything before it (docs/model.md).
#pragma once

#include <filesystem>
#include <string>

#include "model/model.h"
#include "result.h"

namespace facesculpt {

std::string model_bytes(const Model& model);
Result<Model> model_from_bytes(const std::string& bytes, const std::string& where);

// Written atomically (temporary file + rename).
Status save_model(const Model& model, const std::filesystem::path& path);
// Rejects a wrong magic, an unknown version, a truncated file and a bad checksum, naming the
// file and what is wrong.
Result<Model> load_model(const std::filesystem::path& path);

}  // namespace facesculpt
