// MuJoCo timing of mj_forward on an MJCF file exported by `nmsim export`.
//
// Usage: mujoco_bench MODEL.xml STATE_FILE
//
// STATE_FILE holds one line per coordinate of our model, `name q u tau udot`, where udot is
// our forward dynamics at that state. The program checks MuJoCo's qacc against it (joints are
// matched by name; tau goes in qfrc_applied) and then times mj_forward over a set of random
// states. The exported file disables contacts and has no geoms, actuators or constraints, so
// mj_forward is position and velocity kinematics, the mass matrix and its factorisation, the
// bias forces and the solve, plus MuJoCo's fixed per-step bookkeeping. Output: `key value`
// lines on stdout.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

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
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODEL.xml STATE_FILE\n", argv[0]);
    return 2;
  }
  char error[1000] = "";
  mjModel* m = mj_loadXML(argv[1], nullptr, error, sizeof error);
  if (!m) {
    std::fprintf(stderr, "cannot load %s: %s\n", argv[1], error);
    return 1;
  }
  mjData* d = mj_makeData(m);
  std::printf("nq %d\nnv %d\nnbody %d\n", int(m->nq), int(m->nv), int(m->nbody));

  std::vector<Coordinate> state = read_state(argv[2]);
  if (int(state.size()) != m->nv || m->nq != m->nv) {
    std::fprintf(stderr, "state file has %zu coordinates, the MJCF %d (nq %d): not the same model\n",
                 state.size(), int(m->nv), int(m->nq));
    return 1;
  }
  std::vector<int> qadr, dadr;
  for (const Coordinate& c : state) {
    int j = mj_name2id(m, mjOBJ_JOINT, c.name.c_str());
    if (j < 0) {
      std::fprintf(stderr, "MJCF has no joint named `%s`\n", c.name.c_str());
      return 1;
    }
    qadr.push_back(m->jnt_qposadr[j]);
    dadr.push_back(m->jnt_dofadr[j]);
  }

  // Check: qacc at our state against our forward dynamics.
  for (size_t k = 0; k < state.size(); ++k) {
    d->qpos[qadr[k]] = state[k].q;
    d->qvel[dadr[k]] = state[k].u;
    d->qfrc_applied[dadr[k]] = state[k].tau;
  }
  mj_forward(m, d);
  double diff = 0.0, scale = 0.0;
  for (size_t k = 0; k < state.size(); ++k) {
    diff = std::max(diff, std::abs(d->qacc[dadr[k]] - state[k].udot));
    scale = std::max(scale, std::abs(state[k].udot));
  }
  std::printf("check_max_abs_diff %.3e\ncheck_max_abs_udot %.3e\n", diff, scale);

  // Random states, q and u uniform in [-1, 1], applied forces in [-10, 10].
  const int n_states = 32;
  const int nv = m->nv;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<double> qs(n_states * nv), vs(n_states * nv), fs(n_states * nv);
  for (int i = 0; i < n_states * nv; ++i) {
    qs[i] = unit(rng);
    vs[i] = unit(rng);
    fs[i] = 10.0 * unit(rng);
  }
  auto forward = [&](int i) {
    const int s = i % n_states;
    mju_copy(d->qpos, &qs[s * nv], nv);
    mju_copy(d->qvel, &vs[s * nv], nv);
    mju_copy(d->qfrc_applied, &fs[s * nv], nv);
    mj_forward(m, d);
    sink = sink + d->qacc[0];
  };
  std::printf("forward_ns %.2f\n", time_ns(forward, calibrate(forward, 0.05), 15));
  std::printf("version %s\n", mj_versionString());
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
