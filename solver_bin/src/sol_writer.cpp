// sol_writer.cpp - writes AMPL .sol files.
#include "sol_writer.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

namespace nlsolve {

namespace {

// Option values written after "Options": the header's values, padded to the three that
// every .sol reader expects.
std::vector<long> padded_options(const SolData& s) {
  std::vector<long> o = s.options;
  while (o.size() < 3) o.push_back(0);
  if (o.size() > 9) o.resize(9);
  return o;
}

std::string clean_message(const std::string& msg) {
  // No empty line may occur inside the message (an empty line ends it in the text format).
  std::string out;
  size_t i = 0;
  while (i <= msg.size()) {
    size_t e = msg.find('\n', i);
    if (e == std::string::npos) e = msg.size();
    std::string line = msg.substr(i, e - i);
    if (!line.empty()) {
      out += line;
      out += '\n';
    }
    i = e + 1;
  }
  if (out.empty()) out = "(no message)\n";
  return out;
}

bool finish(FILE* f, const std::string& tmp, const std::string& path) {
  bool ok = fflush(f) == 0 && !ferror(f);
  ok = (fclose(f) == 0) && ok;
  if (!ok) {
    std::remove(tmp.c_str());
    return false;
  }
  return std::rename(tmp.c_str(), path.c_str()) == 0;
}

}  // namespace

bool write_sol_text(const std::string& path, const SolData& s) {
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) return false;
  std::fputs(clean_message(s.message).c_str(), f);
  std::fputs("\n", f);
  std::vector<long> o = padded_options(s);
  bool vb = s.has_vbtol && o.size() >= 2 && o[1] == 3;
  std::fprintf(f, "Options\n%d\n", static_cast<int>(o.size()) + (vb ? 2 : 0));
  for (long v : o) std::fprintf(f, "%ld\n", v);
  std::fprintf(f, "%d\n%d\n%d\n%d\n", s.ncon, static_cast<int>(s.duals.size()), s.nvar,
               static_cast<int>(s.primals.size()));
  if (vb) std::fprintf(f, "%.17g\n", s.vbtol);
  for (double d : s.duals) std::fprintf(f, "%.17g\n", d);
  for (double x : s.primals) std::fprintf(f, "%.17g\n", x);
  std::fprintf(f, "objno %d %d\n", s.objno, s.solve_result_num);
  return finish(f, tmp, path);
}

namespace {
// One Fortran-style unformatted record: int32 length, payload, int32 length.
void record(FILE* f, const void* data, uint32_t len) {
  std::fwrite(&len, 4, 1, f);
  if (len) std::fwrite(data, 1, len, f);
  std::fwrite(&len, 4, 1, f);
}
}  // namespace

bool write_sol_binary(const std::string& path, const SolData& s) {
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return false;
  record(f, "binary", 6);
  std::string msg = clean_message(s.message);
  if (!msg.empty() && msg.back() == '\n') msg.pop_back();
  record(f, msg.data(), static_cast<uint32_t>(msg.size()));
  record(f, "", 0);   // end of the message
  std::vector<long> o = padded_options(s);
  bool vb = s.has_vbtol && o.size() >= 2 && o[1] == 3;
  std::string rec("Options");
  auto put32 = [&](int32_t v) { rec.append(reinterpret_cast<const char*>(&v), 4); };
  put32(static_cast<int32_t>(o.size()) + (vb ? 2 : 0));
  for (long v : o) put32(static_cast<int32_t>(v));
  put32(s.ncon);
  put32(static_cast<int32_t>(s.duals.size()));
  put32(s.nvar);
  put32(static_cast<int32_t>(s.primals.size()));
  if (vb) rec.append(reinterpret_cast<const char*>(&s.vbtol), 8);
  record(f, rec.data(), static_cast<uint32_t>(rec.size()));
  record(f, s.duals.data(), static_cast<uint32_t>(s.duals.size() * 8));
  record(f, s.primals.data(), static_cast<uint32_t>(s.primals.size() * 8));
  int32_t objno[2] = {s.objno, s.solve_result_num};
  record(f, objno, 8);
  return finish(f, tmp, path);
}

}  // namespace nlsolve
