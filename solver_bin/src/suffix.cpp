// suffix.cpp - see suffix.hpp.
#include "suffix.hpp"

namespace nlsolve {

const Suffix* find_suffix(const std::vector<Suffix>& suffixes, const std::string& name, int target) {
  const Suffix* found = nullptr;
  for (const Suffix& s : suffixes)
    if ((s.kind & SUFFIX_TARGET) == target && s.name == name) found = &s;
  return found;
}

std::vector<double> dense_values(const Suffix* s, int n) {
  std::vector<double> v(n, 0.0);
  if (s)
    for (size_t k = 0; k < s->index.size(); ++k)
      if (s->index[k] >= 0 && s->index[k] < n) v[s->index[k]] = s->value[k];
  return v;
}

Suffix real_suffix(const std::string& name, int target, const std::vector<double>& values) {
  Suffix s;
  s.name = name;
  s.kind = target | SUFFIX_REAL;
  for (size_t i = 0; i < values.size(); ++i)
    if (values[i] != 0.0) {
      s.index.push_back(static_cast<int>(i));
      s.value.push_back(values[i]);
    }
  return s;
}

}  // namespace nlsolve
