// nl_reader.hpp - reads AMPL .nl files (text "g" and binary "b") into a Problem.
#pragma once
#include <functional>
#include <stdexcept>
#include <string>

#include "problem.hpp"

namespace nlsolve {

// Every problem with the input raises NlError; what() is one line naming the file and the
// line (text) or byte offset (binary) where the problem was found.
class NlError : public std::runtime_error {
 public:
  explicit NlError(const std::string& msg) : std::runtime_error(msg) {}
};

// Called once the header is read, before the body: the counts, options and format are known
// and the bounds, x0 and y0 hold their defaults.
using HeaderCallback = std::function<void(const Problem&)>;

// Reads `path` (which must exist); integer variables are counted (the solve relaxes them).
// Refuses logical and complementarity constraints, imported functions and non-smooth operators with a clear NlError.
Problem read_nl_file(const std::string& path, const HeaderCallback& on_header = nullptr);

// Reads from memory; `name` is used in messages (the fuzz target and tests use this).
Problem read_nl_buffer(const std::string& name, const char* data, size_t size,
                       const HeaderCallback& on_header = nullptr);

// Name of an AMPL opcode (for messages), e.g. "sin"; "" when unknown.
const char* opcode_name(int op);

}  // namespace nlsolve
