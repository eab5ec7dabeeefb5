// The paper's section 5.1 run (two_link, FixTC with the I&I observer, RK4 under a zero-order
// hold, the Table 1 plant) on Pinocchio's C++ API: the baseline that
// `benchmarks/bench_loop.py --cpp` measures fxst's single run against.
//
// It computes what fxst's loop computes (fxst/loop/driver.py, fxst/loop/integrator.py,
// fxst/plants/plant.py, fxst/controllers/fixtc.py, fxst/blocks/*.py), operation for operation
// in the same order, so that on one machine it gives the same bits:
//   - the nominal model is the URDF's; the plant is a copy whose link masses and inertias about
//     the COM follow m0 (1 + mass(t)), I0 (1 + inertia(t)) at every RK4 stage time h dt/2;
//   - the plant's acceleration is pinocchio::aba(plant, q, v, u + d(t)) in the WORLD convention
//     (that of fxst, fxst/robots/dynamics.py), the controller's torque pinocchio::rnea(nominal);
//   - per control tick: e = q - q_ref, law (13), (15), (22), then the controller state by
//     explicit Euler over the control period, then m RK4 steps of dt under the held torque.
// The scenario (reference, d(t), perturbation, gains, x0, v0, dt, ticks) is read from a text
// file that benchmarks/cpp_loop.py writes from fxst's own objects, one "key values..." a line.
// The ideal actuator only (no saturation, delay, lag, noise) and no sensor model: the paper's
// scenario.
//
// Usage: fixtc_loop PARAMS_FILE REPEATS [TRAJECTORY_FILE]
// Prints, one "key values..." a line: the best wall time of REPEATS runs as us_per_step and
// wall_s, the best process CPU time as cpu_s, the final q and v (%.17g), and whether every
// repeat ended in the same state.
// Every run records (q, v, u) at every control tick (as fxst's simulate does, in memory);
// TRAJECTORY_FILE gets the last run's, raw float64, (ticks + 1) x 3 nv, row by row.
//
// Built by benchmarks/cpp_loop.py (g++ -O2, see there why not -march=native). aba and rnea are
// called on Eigen::Ref arguments: the instantiations compiled into libpinocchio_default.so.

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using Vector = Eigen::VectorXd;
using ConstRef = Eigen::Ref<const Vector>;

// offset + amplitude sin(frequency t + phase) (fxst/plants/schedule.py, Sinusoid.sample)
struct Sinusoid {
  double amplitude = 0.0, frequency_rad_s = 1.0, phase_rad = 0.0, offset = 0.0;
  double at(double t) const {
    return offset + amplitude * std::sin(frequency_rad_s * t + phase_rad);
  }
};

// one joint's d_i(t) (N m), fxst/plants/disturbance.py
struct DisturbanceTerm {
  double offset, amplitude, frequency_rad_s, phase_rad, rise, rate_per_s;
  double at(double t) const {
    return offset + amplitude * std::sin(frequency_rad_s * t + phase_rad) +
           rise * (1.0 - std::exp(-rate_per_s * t));
  }
};

// one link's relative mass and inertia schedules (fxst/plants/perturbation.py)
struct LinkPerturbation {
  std::string joint;
  Sinusoid mass, inertia;
};

// FixTC's gains (Table 2; fxst/controllers/fixtc.py, FixTCParams), per joint where fxst has a
// (nv, 1) gain
struct FixTCGains {
  Vector kII, ke1, ke2, ks1, ks2;
  double p1, q1, p2, q2, gamma1, gamma2, gamma3, alpha1, alpha2, epsilon;
};

struct Scenario {
  std::string urdf;
  double dt_s = 0.0;
  int steps_per_period = 1, n_ticks = 0;
  Vector x0, v0;
  std::vector<Sinusoid> reference;  // one per joint: theta_i(t), rad
  std::vector<DisturbanceTerm> disturbance;
  std::vector<LinkPerturbation> perturbation;
  FixTCGains gains;
  double v_max_rad_s = 1e4;
};

// ---- reading the scenario file -------------------------------------------------------------

using Lines = std::multimap<std::string, std::vector<std::string>>;

Lines read_lines(const std::string &path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  Lines lines;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key, w;
    if (!(words >> key) || key[0] == '#') continue;
    std::vector<std::string> values;
    while (words >> w) values.push_back(w);
    lines.emplace(key, values);
  }
  return lines;
}

std::vector<double> numbers(const std::vector<std::string> &words, size_t from = 0) {
  std::vector<double> out;
  for (size_t i = from; i < words.size(); ++i)
    out.push_back(std::strtod(words[i].c_str(), nullptr));
  return out;
}

const std::vector<std::string> &one(const Lines &lines, const std::string &key) {
  if (lines.count(key) != 1) throw std::runtime_error("scenario file: need one line '" + key + "'");
  return lines.find(key)->second;
}

double scalar(const Lines &lines, const std::string &key) { return numbers(one(lines, key)).at(0); }

Vector vector_of(const Lines &lines, const std::string &key) {
  std::vector<double> x = numbers(one(lines, key));
  return Eigen::Map<Vector>(x.data(), static_cast<Eigen::Index>(x.size()));
}

Scenario read_scenario(const std::string &path) {
  const Lines lines = read_lines(path);
  Scenario s;
  s.urdf = one(lines, "urdf").at(0);
  s.dt_s = scalar(lines, "dt_s");
  s.steps_per_period = static_cast<int>(scalar(lines, "steps_per_period"));
  s.n_ticks = static_cast<int>(scalar(lines, "n_ticks"));
  s.v_max_rad_s = scalar(lines, "v_max_rad_s");
  s.x0 = vector_of(lines, "x0");
  s.v0 = vector_of(lines, "v0");
  auto range = lines.equal_range("reference");  // offset amplitude frequency phase
  for (auto it = range.first; it != range.second; ++it) {
    std::vector<double> p = numbers(it->second);
    s.reference.push_back({p.at(1), p.at(2), p.at(3), p.at(0)});
  }
  range = lines.equal_range("disturbance");  // offset amplitude frequency phase rise rate
  for (auto it = range.first; it != range.second; ++it) {
    std::vector<double> p = numbers(it->second);
    s.disturbance.push_back({p.at(0), p.at(1), p.at(2), p.at(3), p.at(4), p.at(5)});
  }
  range = lines.equal_range("perturbation");  // joint, mass (a w ph off), inertia (a w ph off)
  for (auto it = range.first; it != range.second; ++it) {
    std::vector<double> p = numbers(it->second, 1);
    s.perturbation.push_back({it->second.at(0), {p.at(0), p.at(1), p.at(2), p.at(3)},
                              {p.at(4), p.at(5), p.at(6), p.at(7)}});
  }
  FixTCGains &g = s.gains;
  g.kII = vector_of(lines, "kII");
  g.ke1 = vector_of(lines, "ke1");
  g.ke2 = vector_of(lines, "ke2");
  g.ks1 = vector_of(lines, "ks1");
  g.ks2 = vector_of(lines, "ks2");
  for (auto [name, field] : {std::pair{"p1", &g.p1}, {"q1", &g.q1}, {"p2", &g.p2}, {"q2", &g.q2},
                             {"gamma1", &g.gamma1}, {"gamma2", &g.gamma2}, {"gamma3", &g.gamma3},
                             {"alpha1", &g.alpha1}, {"alpha2", &g.alpha2}, {"epsilon", &g.epsilon}})
    *field = scalar(lines, name);
  return s;
}

// ---- the plant: a perturbed copy of the model, d(t), RK4 under a zero-order hold ------------

class Plant {
 public:
  Plant(const pinocchio::Model &nominal, const Scenario &s)
      : model_(nominal), data_(model_), s_(s), applied_(nominal.nv) {
    for (const LinkPerturbation &lp : s.perturbation) {
      if (!model_.existJointName(lp.joint)) throw std::runtime_error("no joint " + lp.joint);
      const auto id = model_.getJointId(lp.joint);
      links_.push_back({id, &lp, model_.inertias[id].mass(), model_.inertias[id].inertia()});
    }
  }

  // the true acceleration (rad/s^2) at stage h (time h dt/2) under the held torque u (N m)
  const Vector &accel(long h, const Vector &q, const Vector &v, const Vector &u) {
    const double t = static_cast<double>(h) * (s_.dt_s / 2.0);
    if (h != synced_) {  // RK4's two mid-points share one
      set_inertials(t);
      synced_ = h;
    }
    for (Eigen::Index i = 0; i < u.size(); ++i) applied_[i] = u[i] + s_.disturbance[i].at(t);
    return pinocchio::aba(model_, data_, ConstRef(q), ConstRef(v), ConstRef(applied_),
                          pinocchio::Convention::WORLD);
  }

  // m RK4 steps of dt from stage h0 under the held torque u; a_first = accel(h0, q, v, u)
  // (fxst/loop/integrator.py, rk4_zoh on a vector space)
  void advance(Vector &q, Vector &v, const Vector &u, long h0, int m, const Vector &a_first) {
    const double dt = s_.dt_s, h2 = dt / 2.0, h6 = dt / 6.0;
    for (int j = 0; j < m; ++j) {
      const long h = h0 + 2 * j;
      a1_ = j == 0 ? a_first : accel(h, q, v, u);
      v2_ = v + h2 * a1_;
      a2_ = accel(h + 1, q + h2 * v, v2_, u);
      v3_ = v + h2 * a2_;
      a3_ = accel(h + 1, q + h2 * v2_, v3_, u);
      v4_ = v + dt * a3_;
      a4_ = accel(h + 2, q + dt * v3_, v4_, u);
      q = q + h6 * (v + 2.0 * (v2_ + v3_) + v4_);
      v = v + h6 * (a1_ + 2.0 * (a2_ + a3_) + a4_);
    }
  }

 private:
  struct Link {
    pinocchio::JointIndex id;
    const LinkPerturbation *schedule;
    double m0;
    pinocchio::Symmetric3 i0;
  };

  void set_inertials(double t) {
    for (const Link &l : links_) {
      pinocchio::Inertia &live = model_.inertias[l.id];
      live.mass() = l.m0 * (1.0 + l.schedule->mass.at(t));
      live.inertia().data() = l.i0.data() * (1.0 + l.schedule->inertia.at(t));
    }
  }

  pinocchio::Model model_;
  pinocchio::Data data_;
  const Scenario &s_;
  std::vector<Link> links_;
  long synced_ = -1;
  Vector applied_, a1_, a2_, a3_, a4_, v2_, v3_, v4_;
};

// ---- FixTC: surface (13), I&I observer (15), (21), generalized super-twisting (22) ----------

class FixTC {
 public:
  FixTC(const pinocchio::Model &nominal, const FixTCGains &g)
      : model_(nominal), data_(model_), g_(g), r1_(g.p1 / g.q1), r2_(g.q2 / g.p2) {
    const double a1 = g.alpha1, a2 = g.alpha2, g1 = g.gamma1, g2 = g.gamma2, g3 = g.gamma3;
    // f1 = sign(S) sum_k c_k |S|^p_k, f2 likewise (fxst/blocks/super_twisting.py)
    p12_ = {0.5, a1, a2, 0.0, a1 - 0.5, 2 * a1 - 1, a2 - 0.5, 2 * a2 - 1, a1 + a2 - 1};
    c1_ = {g1, g2, g3, 0, 0, 0, 0, 0, 0};
    c2_ = {0, 0, 0, 0.5 * std::pow(g1, 2.0), (0.5 + a1) * g1 * g2, a1 * std::pow(g2, 2.0),
           (0.5 + a2) * g1 * g3, a2 * std::pow(g3, 2.0), (a1 + a2) * g2 * g3};
    const Eigen::Index nv = nominal.nv;
    z_.resize(nv), chi_.resize(nv), a_cmd_.resize(nv), eta_hat_.resize(nv), f2_.resize(nv);
  }

  // z(0) = -kII v(0) (eta_hat(0) = 0), chi(0) = 0
  void reset(const Vector &v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) z_[i] = 0.0 - g_.kII[i] * v[i];
    chi_.setZero();
  }

  // the torque (22) (N m) at the true state, error e (rad), de (rad/s), a_ref (rad/s^2)
  const Vector &law(const Vector &q, const Vector &v, const Vector &e, const Vector &de,
                    const Vector &a_ref) {
    for (Eigen::Index i = 0; i < e.size(); ++i) {
      const double a = std::abs(e[i]);
      const double w1 = std::pow(a, r1_ - 1.0);
      const double w2 = std::pow(std::max(a, 1e-300), r2_ - 1.0);  // finite at e = 0
      const double s = de[i] + e[i] * (g_.ke1[i] * w1 + g_.ke2[i] * w2);
      const double on = a >= g_.epsilon ? 1.0 : 0.0;  // the Psi switch, per joint
      const double psi = r1_ * g_.ke1[i] * w1 + (r2_ * g_.ke2[i]) * (w2 * on);
      double f1, f2;
      reaching(s, f1, f2);
      eta_hat_[i] = z_[i] + g_.kII[i] * v[i];
      a_cmd_[i] = a_ref[i] - psi * de[i] - g_.ks1[i] * f1 + chi_[i] - eta_hat_[i];
      f2_[i] = f2;
    }
    return pinocchio::rnea(model_, data_, ConstRef(q), ConstRef(v), ConstRef(a_cmd_));
  }

  // x <- x + T_c x_dot, with x_dot of (21) and (22) for the torque the law returned
  void step(double period) {
    for (Eigen::Index i = 0; i < z_.size(); ++i) {
      const double z_dot = -g_.kII[i] * (a_cmd_[i] + eta_hat_[i]);
      const double chi_dot = -g_.ks2[i] * f2_[i];
      z_[i] = z_[i] + period * z_dot;
      chi_[i] = chi_[i] + period * chi_dot;
    }
  }

 private:
  // f1(S), f2(S) of Lemma 1, both sums taken in fxst's order (one power per exponent, then
  // term by term from 0)
  void reaching(double s, double &f1, double &f2) const {
    const double a = std::abs(s), sg = s > 0 ? 1.0 : s < 0 ? -1.0 : s == 0 ? 0.0 : s;  // np.sign
    double sum1 = 0.0, sum2 = 0.0;
    for (int k = 0; k < 9; ++k) {
      const double pw = std::pow(a, p12_[k]);
      sum1 = sum1 + pw * c1_[k];
      sum2 = sum2 + pw * c2_[k];
    }
    f1 = sg * sum1;
    f2 = sg * sum2;
  }

  pinocchio::Model model_;
  pinocchio::Data data_;
  const FixTCGains &g_;
  double r1_, r2_;
  std::vector<double> p12_, c1_, c2_;
  Vector z_, chi_, a_cmd_, eta_hat_, f2_;
};

// ---- the loop -----------------------------------------------------------------------------

struct RunResult {
  Vector q, v;
  bool diverged = false;
};

// the reference (q_ref, v_ref, a_ref) at t (fxst/reference.py, Reference.sample; neutral = 0)
void reference_at(const Scenario &s, double t, Vector &qr, Vector &vr, Vector &ar) {
  for (size_t i = 0; i < s.reference.size(); ++i) {
    const Sinusoid &r = s.reference[i];
    const double arg = r.frequency_rad_s * t + r.phase_rad, sn = std::sin(arg);
    qr[i] = r.offset + r.amplitude * sn + 0.0;
    vr[i] = r.amplitude * r.frequency_rad_s * std::cos(arg);
    ar[i] = -r.amplitude * r.frequency_rad_s * r.frequency_rad_s * sn;
  }
}

// one run; trajectory gets the (q, v, u) of every tick appended
RunResult run(const pinocchio::Model &nominal, const Scenario &s, std::vector<double> &trajectory) {
  const Eigen::Index nv = nominal.nv;
  const int m = s.steps_per_period;
  const double half_dt = s.dt_s / 2.0, period = m * s.dt_s;
  Plant plant(nominal, s);
  FixTC fixtc(nominal, s.gains);
  Vector q = s.x0, v = s.v0, qr(nv), vr(nv), ar(nv), e(nv), de(nv), u(nv), a1(nv);
  RunResult out;
  for (int k = 0; k <= s.n_ticks; ++k) {
    const long h0 = 2L * k * m;
    const double t = static_cast<double>(h0) * half_dt;
    reference_at(s, t, qr, vr, ar);
    e = q - qr;
    de = v - vr;
    if (k == 0) fixtc.reset(v);
    u = fixtc.law(q, v, e, de, ar);
    a1 = plant.accel(h0, q, v, u);
    for (const Vector *x : {&q, &v, &u})
      trajectory.insert(trajectory.end(), x->data(), x->data() + nv);
    if (k == s.n_ticks) break;
    fixtc.step(period);
    plant.advance(q, v, u, h0, m, a1);
    if (!(v.cwiseAbs().maxCoeff() < s.v_max_rad_s)) {
      out.diverged = true;
      break;
    }
  }
  out.q = q;
  out.v = v;
  return out;
}

void print_vector(const char *key, const Vector &x) {
  std::printf("%s", key);
  for (Eigen::Index i = 0; i < x.size(); ++i) std::printf(" %.17g", x[i]);
  std::printf("\n");
}

}  // namespace

int main(int argc, char **argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: %s PARAMS_FILE REPEATS [TRAJECTORY_FILE]\n", argv[0]);
    return 2;
  }
  try {
    const Scenario s = read_scenario(argv[1]);
    const int repeats = std::max(1, std::atoi(argv[2]));
    pinocchio::Model nominal;
    pinocchio::urdf::buildModel(s.urdf, nominal);
    std::vector<double> trajectory;  // recorded at every tick, as fxst's simulate records
    double best = std::numeric_limits<double>::infinity(), best_cpu = best;
    RunResult first, last;
    bool same = true;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::clock_t c0 = std::clock();
      trajectory.clear();
      trajectory.reserve(static_cast<size_t>(s.n_ticks + 1) * 3 * nominal.nv);
      last = run(nominal, s, trajectory);
      const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - t0;
      best = std::min(best, wall.count());
      best_cpu = std::min(best_cpu, static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
      if (r == 0) first = last;
      same = same && first.q == last.q && first.v == last.v;
    }
    const double steps = static_cast<double>(s.n_ticks) * s.steps_per_period;
    std::printf("us_per_step %.6g\nwall_s %.6g\ncpu_s %.6g\nrepeats %d\n", best / steps * 1e6, best,
                best_cpu, repeats);
    print_vector("q", last.q);
    print_vector("v", last.v);
    std::printf("diverged %d\nrepeats_identical %d\n", last.diverged ? 1 : 0, same ? 1 : 0);
    if (argc == 4) {
      std::ofstream f(argv[3], std::ios::binary);
      f.write(reinterpret_cast<const char *>(trajectory.data()),
              static_cast<std::streamsize>(trajectory.size() * sizeof(double)));
    }
  } catch (const std::exception &exc) {
    std::fprintf(stderr, "fixtc_loop: %s\n", exc.what());
    return 1;
  }
  return 0;
}
