// problem.hpp - the plain in-memory form of an .nl file, as read by nl_reader.
//
// Everything is in .nl order (variables 0..n-1, constraints 0..m-1, objectives 0..nobj-1).
// Expressions are trees in an ExprPool: node ids index ExprPool::nodes, children are listed
// in ExprPool::kids.  Opcodes are AMPL's (0 plus ... 54 sumlist, 76-78 the constant powers);
// leaves use OP_NUM (a constant) and OP_VAR (a variable 0..n-1 or a defined variable n..n+nv-1).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "suffix.hpp"

namespace nlsolve {

enum : int { OP_NUM = 80, OP_VAR = 82 };

struct ENode {
  int op = OP_NUM;   // AMPL opcode, or OP_NUM / OP_VAR
  int nk = 0;        // number of children
  int k0 = 0;        // offset of the first child in ExprPool::kids
  int idx = 0;       // OP_VAR: variable index
  double c = 0.0;    // OP_NUM: value
};

struct ExprPool {
  std::vector<ENode> nodes;
  std::vector<int> kids;
  const int* kid(int node) const { return kids.data() + nodes[node].k0; }
};

struct LinTerm {
  int var;
  double coef;
};

struct DefVar {                 // a V segment: sum of lin + expr
  std::vector<LinTerm> lin;
  int expr = -1;                // root node id (never -1 once defined)
  bool defined = false;
};

struct Problem {
  std::string path;
  bool binary = false;
  std::vector<long> ampl_options;   // header line 1 (without the count)
  bool has_vbtol = false;
  double vbtol = 0.0;

  int n = 0, m = 0, nobj = 0, nranges = 0, neqns = 0, nlogical = 0;
  int nlc = 0, nlo = 0;
  int nlvc = 0, nlvo = 0, nlvb = 0;
  int nfunc = 0, arith = 0, flags = 0;
  int nzc = 0, nzo = 0;
  int nbinary = 0, ninteger = 0;   // header line 7: binary, and other integer variables (relaxed)
  int maxrowname = 0, maxcolname = 0;
  int ncommon[5] = {0, 0, 0, 0, 0};   // b, c, o, c1, o1
  int nv() const { return ncommon[0] + ncommon[1] + ncommon[2] + ncommon[3] + ncommon[4]; }

  std::vector<double> xl, xu, gl, gu;   // bounds (+-inf where absent)
  std::vector<double> x0, y0;           // initial primal / dual (AMPL sign), 0 where absent
  std::vector<char> has_x0, has_y0;
  std::vector<int> con_expr, obj_expr;  // root node of the nonlinear part (never -1 after reading)
  std::vector<int> obj_sense;           // 0 minimise, 1 maximise
  std::vector<std::vector<LinTerm>> con_lin, obj_lin;   // J and G segments
  std::vector<DefVar> defvars;          // index i - n
  std::vector<Suffix> suffixes;         // every S segment, in file order
  ExprPool pool;
};

}  // namespace nlsolve
