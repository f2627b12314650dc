#include "eval/under_skin.h"

#include <algorithm>

#include "parallel_for.h"

namespace facesculpt {

UnderSkin under_skin(const WindingNumber& w, const BoneState& bones) {
  UnderSkin u;
  for (size_t v = 0; v < bones.skull.size(); ++v)
    if (w.fast(bones.skull[v]) > 0.5) u.skull.push_back(int(v));
  for (size_t v = 0; v < bones.jaw.size(); ++v)
    if (w.fast(bones.jaw[v]) > 0.5) u.jaw.push_back(int(v));
  return u;
}

double share_under_skin(const WindingNumber& w, const UnderSkin& under, const BoneState& bones, int threads) {
  const size_t n = under.size();
  if (n == 0) return 1;
  std::vector<char> in(n, 0);
  parallel_for(int(n), std::max(1, threads), [&](int j) {
    const bool skull = j < int(under.skull.size());
    const Vec3& p = skull ? bones.skull[under.skull[j]] : bones.jaw[under.jaw[j - under.skull.size()]];
    in[j] = w.fast(p) > 0.5;
  });
  return double(std::count(in.begin(), in.end(), 1)) / double(n);
}

}  // namespace facesculpt
