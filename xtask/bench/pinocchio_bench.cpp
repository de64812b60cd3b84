// Pinocchio timing of ABA, CRBA and RNEA on a URDF exported by `nmsim export`.
//
// Usage: pinocchio_bench MODEL.urdf GX GY GZ STATE_FILE
//
// URDF carries no gravity, so the model's gravity is passed on the command line. STATE_FILE
// holds one line per coordinate of our model, `name q u tau udot`, where udot is our forward
// dynamics at that state: the program checks Pinocchio's ABA against it (joints are matched by
// name, so the exported tree's joint order does not matter) and then times each algorithm over
// a set of random states. Output: `key value` lines on stdout.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace pin = pinocchio;

struct Coordinate {
  std::string name;
  double q, u, tau, udot;
};

static std::vector<Coordinate> read_state(const char* path) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "cannot read state file %s\n", path);
    std::exit(2);
  }
  std::vector<Coordinate> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream s(line);
    Coordinate c;
    if (!(s >> c.name >> c.q >> c.u >> c.tau >> c.udot)) {
      std::fprintf(stderr, "%s: bad line `%s` (expected: name q u tau udot)\n", path, line.c_str());
      std::exit(2);
    }
    out.push_back(c);
  }
  return out;
}

static volatile double sink = 0.0;

// Median over `runs` of the mean time per call (ns) of `f(i)` over `iters` calls.
template <typename F>
static double time_ns(F&& f, int iters, int runs) {
  std::vector<double> per_call;
  for (int r = 0; r < runs; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < iters; ++i) f(i);
    auto t1 = std::chrono::steady_clock::now();
    per_call.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / iters);
  }
  std::sort(per_call.begin(), per_call.end());
  return per_call[per_call.size() / 2];
}

// Iterations so that one run takes about `seconds`.
template <typename F>
static int calibrate(F&& f, double seconds) {
  int iters = 16;
  for (;;) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < iters; ++i) f(i);
    double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (dt > seconds / 4 || iters > (1 << 26)) return std::max(16, int(iters * seconds / dt));
    iters *= 4;
  }
}

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: %s MODEL.urdf GX GY GZ STATE_FILE\n", argv[0]);
    return 2;
  }
  pin::Model model;
  pin::urdf::buildModel(argv[1], model);
  model.gravity.linear() << std::atof(argv[2]), std::atof(argv[3]), std::atof(argv[4]);
  pin::Data data(model);
  std::printf("nq %d\nnv %d\nnjoints %d\n", int(model.nq), int(model.nv), int(model.njoints));

  // Our coordinate k is Pinocchio's velocity index idx[k].
  std::vector<Coordinate> state = read_state(argv[5]);
  if (int(state.size()) != model.nv || model.nq != model.nv) {
    std::fprintf(stderr, "state file has %zu coordinates, the URDF %d (nq %d): not the same model\n",
                 state.size(), int(model.nv), int(model.nq));
    return 1;
  }
  std::vector<int> idx;
  for (const Coordinate& c : state) {
    if (!model.existJointName(c.name)) {
      std::fprintf(stderr, "URDF has no joint named `%s`\n", c.name.c_str());
      return 1;
    }
    idx.push_back(model.idx_vs[model.getJointId(c.name)]);
  }

  // Check: ABA at our state against our forward dynamics.
  Eigen::VectorXd q(model.nq), v(model.nv), tau(model.nv);
  for (size_t k = 0; k < state.size(); ++k) {
    q[idx[k]] = state[k].q;
    v[idx[k]] = state[k].u;
    tau[idx[k]] = state[k].tau;
  }
  pin::aba(model, data, q, v, tau);
  double diff = 0.0, scale = 0.0;
  for (size_t k = 0; k < state.size(); ++k) {
    diff = std::max(diff, std::abs(data.ddq[idx[k]] - state[k].udot));
    scale = std::max(scale, std::abs(state[k].udot));
  }
  std::printf("check_max_abs_diff %.3e\ncheck_max_abs_udot %.3e\n", diff, scale);

  // Random states, q and u uniform in [-1, 1], tau in [-10, 10].
  const int n_states = 32;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Eigen::VectorXd> qs, vs, taus, as;
  for (int s = 0; s < n_states; ++s) {
    Eigen::VectorXd qq(model.nq), vv(model.nv), tt(model.nv), aa(model.nv);
    for (int i = 0; i < model.nq; ++i) qq[i] = unit(rng);
    for (int i = 0; i < model.nv; ++i) {
      vv[i] = unit(rng);
      tt[i] = 10.0 * unit(rng);
      aa[i] = 0.0;
    }
    qs.push_back(qq);
    vs.push_back(vv);
    taus.push_back(tt);
    as.push_back(aa);
  }
  const int runs = 15;
  auto aba = [&](int i) {
    const int s = i % n_states;
    pin::aba(model, data, qs[s], vs[s], taus[s]);
    sink = sink + data.ddq[0];
  };
  auto crba = [&](int i) {
    pin::crba(model, data, qs[i % n_states]);
    sink = sink + data.M(0, 0);
  };
  // RNEA with zero acceleration: the bias forces, the counterpart of our forcing F.
  auto rnea = [&](int i) {
    const int s = i % n_states;
    pin::rnea(model, data, qs[s], vs[s], as[s]);
    sink = sink + data.tau[0];
  };
  std::printf("aba_ns %.2f\n", time_ns(aba, calibrate(aba, 0.05), runs));
  std::printf("crba_ns %.2f\n", time_ns(crba, calibrate(crba, 0.05), runs));
  std::printf("rnea_ns %.2f\n", time_ns(rnea, calibrate(rnea, 0.05), runs));
  std::printf("version %s\n", PINOCCHIO_VERSION);
  return 0;
}
