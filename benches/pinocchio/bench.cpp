// Timing of Pinocchio's dynamics algorithms, the reference the iivs benchmarks are
// compared with.
//
//   bench MODEL_TXT STATES_CSV [--reps N] [--min-ms T] [--only OP]
//
// MODEL_TXT is written by export_model.py (the model, rebuilt here with
// Model::addJoint / appendBodyToJoint / addFrame, so no URDF parser and no
// compiled Pinocchio library is needed: everything is instantiated from the
// headers in this translation unit).  STATES_CSV holds the states (q, v, a, tau)
// that every timed call cycles through.  Before timing, the rebuilt model must
// reproduce the reference values stored in MODEL_TXT.
//
// Prints one JSON object on stdout: ns per call, median over the repetitions.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea.hpp"

namespace pin = pinocchio;
using Vec = Eigen::VectorXd;

namespace {

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "bench: " << msg << std::endl;
  std::exit(1);
}

struct Check {
  std::string what;
  std::vector<double> values;
};

struct Loaded {
  pin::Model model;
  std::string robot, urdf, link;
  pin::FrameIndex frame_id = 0;
  std::vector<std::string> joint_types;  // per joint, in model order
  std::vector<Check> checks;
};

Eigen::Vector3d read3(std::istream& in) {
  Eigen::Vector3d x;
  for (int i = 0; i < 3; ++i) in >> x[i];
  return x;
}

Eigen::Matrix3d read33(std::istream& in) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) in >> r(i, j);
  return r;
}

pin::JointModel make_joint(const std::string& type, const Eigen::Vector3d& axis) {
  if (type == "RX") return pin::JointModelRX();
  if (type == "RY") return pin::JointModelRY();
  if (type == "RZ") return pin::JointModelRZ();
  if (type == "RU") return pin::JointModelRevoluteUnaligned(axis);
  if (type == "PX") return pin::JointModelPX();
  if (type == "PY") return pin::JointModelPY();
  if (type == "PZ") return pin::JointModelPZ();
  if (type == "PU") return pin::JointModelPrismaticUnaligned(axis);
  if (type == "RUBX") return pin::JointModelRUBX();
  if (type == "RUBY") return pin::JointModelRUBY();
  if (type == "RUBZ") return pin::JointModelRUBZ();
  if (type == "RUBU") return pin::JointModelRevoluteUnboundedUnaligned(axis);
  fail("unknown joint type " + type);
}

Loaded load_model(const std::string& path) {
  std::ifstream f(path);
  if (!f) fail("cannot open " + path);
  Loaded L;
  std::string line;
  int nq = -1, nv = -1;
  bool header = false;
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "iivs-pinocchio-model") {
      int version = 0;
      in >> version;
      if (version != 1) fail("unsupported model file version");
      header = true;
    } else if (key == "robot") {
      in >> L.robot;
    } else if (key == "urdf") {
      in >> L.urdf;
    } else if (key == "nq") {
      std::string nvkey;
      in >> nq >> nvkey >> nv;
    } else if (key == "joint") {
      std::string name, type;
      long parent;
      in >> name >> parent >> type;
      const Eigen::Vector3d axis = read3(in);
      const Eigen::Vector3d t = read3(in);
      const Eigen::Matrix3d R = read33(in);
      double mass;
      in >> mass;
      const Eigen::Vector3d com = read3(in);
      double ixx, ixy, ixz, iyy, iyz, izz;
      in >> ixx >> ixy >> ixz >> iyy >> iyz >> izz;
      if (!in) fail("malformed joint line: " + line);
      Eigen::Matrix3d I;
      I << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
      const pin::JointIndex id =
          L.model.addJoint(static_cast<pin::JointIndex>(parent), make_joint(type, axis), pin::SE3(R, t), name);
      L.model.appendBodyToJoint(id, pin::Inertia(mass, com, I), pin::SE3::Identity());
      L.joint_types.push_back(type);
    } else if (key == "frame") {
      std::string name;
      long parent;
      in >> name >> parent;
      const Eigen::Vector3d t = read3(in);
      const Eigen::Matrix3d R = read33(in);
      if (!in) fail("malformed frame line: " + line);
      L.link = name;
      L.frame_id = L.model.addFrame(
          pin::Frame(name, static_cast<pin::JointIndex>(parent), pin::SE3(R, t), pin::OP_FRAME));
    } else if (key == "check") {
      Check c;
      std::size_t n;
      in >> c.what >> n;
      c.values.resize(n);
      for (auto& x : c.values) in >> x;
      if (!in) fail("malformed check line for " + c.what);
      L.checks.push_back(c);
    } else {
      fail("unknown record " + key);
    }
  }
  if (!header) fail(path + " is not an iivs-pinocchio-model file");
  if (L.model.nq != nq || L.model.nv != nv) fail("rebuilt model has different nq/nv than the file says");
  if (L.link.empty()) fail("no frame record");
  L.model.gravity.linear(Eigen::Vector3d(0.0, 0.0, -9.81));
  return L;
}

struct State {
  Vec q, v, a, tau;  // q in Pinocchio's configuration space
};

std::vector<State> load_states(const std::string& path, const Loaded& L) {
  std::ifstream f(path);
  if (!f) fail("cannot open " + path);
  const pin::Model& m = L.model;
  const int nv = m.nv;
  std::string line;
  std::getline(f, line);  // header
  std::vector<State> states;
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    std::vector<double> x;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) x.push_back(std::strtod(cell.c_str(), nullptr));
    if (static_cast<int>(x.size()) != 4 * nv) fail("states row has the wrong number of columns");
    State s;
    s.q.resize(m.nq);
    for (pin::JointIndex j = 1; j < static_cast<pin::JointIndex>(m.njoints); ++j) {
      const int iq = m.idx_qs[j], iv = m.idx_vs[j];
      if (m.nqs[j] == 2) {  // continuous: (cos, sin) of our angle
        s.q[iq] = std::cos(x[iv]);
        s.q[iq + 1] = std::sin(x[iv]);
      } else {
        s.q[iq] = x[iv];
      }
    }
    s.v = Eigen::Map<Vec>(x.data() + nv, nv);
    s.a = Eigen::Map<Vec>(x.data() + 2 * nv, nv);
    s.tau = Eigen::Map<Vec>(x.data() + 3 * nv, nv);
    states.push_back(s);
  }
  if (states.empty()) fail("no states in " + path);
  return states;
}

void compare(const std::string& what, const Eigen::MatrixXd& got, const std::vector<double>& want) {
  // want is row-major (numpy ravel)
  if (static_cast<std::size_t>(got.size()) != want.size()) fail("check " + what + ": size mismatch");
  double err = 0.0, scale = 1.0;
  for (Eigen::Index i = 0; i < got.rows(); ++i)
    for (Eigen::Index j = 0; j < got.cols(); ++j) {
      const double w = want[static_cast<std::size_t>(i * got.cols() + j)];
      err = std::max(err, std::abs(got(i, j) - w));
      scale = std::max(scale, std::abs(w));
    }
  if (err > 1e-9 * scale) {
    std::ostringstream m;
    m << "check " << what << " failed: max error " << err;
    fail(m.str());
  }
}

void verify(const Loaded& L, const State& s) {
  pin::Data d(L.model);
  const pin::Model& m = L.model;
  for (const auto& c : L.checks) {
    if (c.what == "rnea") {
      compare(c.what, pin::rnea(m, d, s.q, s.v, s.a), c.values);
    } else if (c.what == "crba") {
      Eigen::MatrixXd M = pin::crba(m, d, s.q);
      M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
      compare(c.what, M, c.values);
    } else if (c.what == "aba") {
      compare(c.what, pin::aba(m, d, s.q, s.v, s.tau), c.values);
    } else if (c.what == "J") {
      pin::Data::Matrix6x J = pin::Data::Matrix6x::Zero(6, m.nv);
      pin::computeFrameJacobian(m, d, s.q, L.frame_id, pin::LOCAL_WORLD_ALIGNED, J);
      compare(c.what, J, c.values);
    } else if (c.what == "Jdot") {
      pin::Data::Matrix6x dJ = pin::Data::Matrix6x::Zero(6, m.nv);
      pin::computeJointJacobiansTimeVariation(m, d, s.q, s.v);
      pin::getFrameJacobianTimeVariation(m, d, L.frame_id, pin::LOCAL_WORLD_ALIGNED, dJ);
      compare(c.what, dJ, c.values);
    } else if (c.what == "position") {
      pin::forwardKinematics(m, d, s.q);
      pin::updateFramePlacement(m, d, L.frame_id);
      compare(c.what, d.oMf[L.frame_id].translation(), c.values);
    } else {
      fail("unknown check " + c.what);
    }
  }
}

volatile double g_sink = 0.0;

// Median ns per call of f(state) over `reps` repetitions; each repetition cycles
// through the states for at least min_ms (the call count is calibrated once).
template <class F>
double time_ns(const F& f, const std::vector<State>& states, int reps, double min_ms, double* best) {
  using clk = std::chrono::steady_clock;
  const std::size_t n = states.size();
  auto run = [&](std::size_t calls) {
    std::size_t k = 0;
    const auto t0 = clk::now();
    for (std::size_t i = 0; i < calls; ++i) {
      f(states[k]);
      if (++k == n) k = 0;
    }
    return std::chrono::duration<double, std::nano>(clk::now() - t0).count();
  };
  run(2 * n);  // warm-up
  std::size_t calls = n;
  while (run(calls) < min_ms * 1e6) calls *= 2;
  std::vector<double> per_call;
  for (int r = 0; r < reps; ++r) per_call.push_back(run(calls) / static_cast<double>(calls));
  std::sort(per_call.begin(), per_call.end());
  *best = per_call.front();
  return per_call[per_call.size() / 2];
}

// Makes `calls` calls of f, cycling through the states, and nothing else: with --count, the
// one function callgrind counts (benches/callgrind.sh --pinocchio toggles collection on it).
template <class F>
__attribute__((noinline)) void counted_calls(const F& f, const std::vector<State>& states, std::size_t calls) {
  std::size_t k = 0;
  for (std::size_t i = 0; i < calls; ++i) {
    f(states[k]);
    if (++k == states.size()) k = 0;
  }
}

std::string json_str(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: bench MODEL_TXT STATES_CSV [--reps N] [--min-ms T] [--only OP]" << std::endl;
    return 2;
  }
  int reps = 15;
  double min_ms = 20.0;
  std::string count_op;  // --count OP: make --calls N calls of OP only, untimed (for callgrind)
  std::string only_op;   // --only OP: time OP alone (benches/compare.sh alternates op by op)
  std::size_t count_calls = 400;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (a == "--min-ms" && i + 1 < argc) min_ms = std::atof(argv[++i]);
    else if (a == "--count" && i + 1 < argc) count_op = argv[++i];
    else if (a == "--only" && i + 1 < argc) only_op = argv[++i];
    else if (a == "--calls" && i + 1 < argc) count_calls = std::strtoul(argv[++i], nullptr, 10);
    else fail("unknown argument " + a);
  }

  const Loaded L = load_model(argv[1]);
  const std::vector<State> states = load_states(argv[2], L);
  verify(L, states.front());

  const pin::Model& m = L.model;
  pin::Data d(m);
  const pin::FrameIndex fid = L.frame_id;
  pin::Data::Matrix6x J = pin::Data::Matrix6x::Zero(6, m.nv);
  pin::Data::Matrix6x dJ = pin::Data::Matrix6x::Zero(6, m.nv);

  std::ostringstream med, mins;
  med.setf(std::ios::fixed);
  med.precision(1);
  mins.setf(std::ios::fixed);
  mins.precision(1);
  bool first = true;
  // Times one algorithm; the lambda is a template argument, so the call is inlined.
  auto record = [&](const char* name, const auto& f) {
    if (!count_op.empty()) {
      if (count_op == name) counted_calls(f, states, count_calls);
      return;
    }
    if (!only_op.empty() && only_op != name) return;
    double best = 0.0;
    const double ns = time_ns(f, states, reps, min_ms, &best);
    // keep the results observable
    g_sink = g_sink + d.tau[0] + d.M(0, 0) + d.nle[0] + d.g[0] + d.C(0, 0) + d.ddq[0] + J(0, 0) + dJ(0, 0) +
             d.oMi[m.njoints - 1].translation()[0];
    med << (first ? "" : ", ") << json_str(name) << ": " << ns;
    mins << (first ? "" : ", ") << json_str(name) << ": " << best;
    first = false;
  };

  // Pinocchio's default conventions throughout (crba and aba with Convention::LOCAL).
  record("fk", [&](const State& s) { pin::forwardKinematics(m, d, s.q); });
  record("rnea", [&](const State& s) { pin::rnea(m, d, s.q, s.v, s.a); });
  record("crba", [&](const State& s) { pin::crba(m, d, s.q); });
  record("nle", [&](const State& s) { pin::nonLinearEffects(m, d, s.q, s.v); });
  record("gravity", [&](const State& s) { pin::computeGeneralizedGravity(m, d, s.q); });
  record("coriolis", [&](const State& s) { pin::computeCoriolisMatrix(m, d, s.q, s.v); });
  record("aba", [&](const State& s) { pin::aba(m, d, s.q, s.v, s.tau); });
  record("frame_jacobian",
         [&](const State& s) { pin::computeFrameJacobian(m, d, s.q, fid, pin::LOCAL_WORLD_ALIGNED, J); });
  record("jacobian_dot", [&](const State& s) {
    pin::computeJointJacobiansTimeVariation(m, d, s.q, s.v);
    pin::getFrameJacobianTimeVariation(m, d, fid, pin::LOCAL_WORLD_ALIGNED, dJ);
  });

  if (!count_op.empty()) {
    std::cout << "{\"counted\": " << json_str(count_op) << ", \"calls\": " << count_calls << "}" << std::endl;
    return 0;
  }
  std::cout << "{\"urdf\": " << json_str(L.urdf) << ", \"robot\": " << json_str(L.robot)
            << ", \"link\": " << json_str(L.link) << ", \"nq\": " << m.nq << ", \"nv\": " << m.nv
            << ", \"pinocchio_version\": " << json_str(PINOCCHIO_VERSION) << ", \"states\": " << json_str(argv[2])
            << ", \"n_states\": " << states.size() << ", \"repetitions\": " << reps
            << ", \"ns_per_call\": {" << med.str() << "}, \"ns_per_call_min\": {" << mins.str() << "}}"
            << std::endl;
  return 0;
}
