#include "tlsbim/processing/regularise.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>

#include "tlsbim/processing/openings.hpp"

namespace tlsbim::proc {
namespace {

// Variables per opening i: x (left edge along its facade), y (sill height, world z), w, h.
enum Var { X = 0, Y = 1, W = 2, H = 3 };
constexpr int kVars = 4;
constexpr double kPinWeight = 1e6;
constexpr double kMinBandwidth = 0.01;
constexpr int kActiveSetRounds = 8;

struct Item {
  Opening* opening = nullptr;
  int facade = -1;
  int wall = -1;
  double x = 0, y = 0, w = 0, h = 0;
};

// A linear equality sum(coefficients * z) = 0 and what it says.
struct Constraint {
  std::vector<std::pair<int, double>> terms;  // (variable index, coefficient)
  std::string text;
  std::vector<int> items;
};

// Bounds of one variable (a size) from its cluster: mean +- 2 RMSE.
struct Bound {
  int var = 0;
  double lo = 0, hi = 0;
};

// Flat-kernel mean shift (Comaniciu and Meer) on points of any dimension: the mode each
// point climbs to; points whose modes lie within half the bandwidth form one cluster.
std::vector<int> mean_shift(const std::vector<Eigen::VectorXd>& points, double bandwidth) {
  std::vector<Eigen::VectorXd> modes = points;
  for (auto& m : modes) {
    for (int it = 0; it < 100; ++it) {
      Eigen::VectorXd sum = Eigen::VectorXd::Zero(m.size());
      int n = 0;
      for (const auto& p : points) {
        if ((p - m).norm() <= bandwidth) {
          sum += p;
          ++n;
        }
      }
      const Eigen::VectorXd next = sum / n;
      const bool done = (next - m).norm() < 1e-9;
      m = next;
      if (done) break;
    }
  }
  std::vector<int> label(points.size(), -1);
  int clusters = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (label[i] >= 0) continue;
    label[i] = clusters;
    for (std::size_t j = i + 1; j < points.size(); ++j) {
      if (label[j] < 0 && (modes[j] - modes[i]).norm() <= 0.5 * bandwidth) label[j] = clusters;
    }
    ++clusters;
  }
  return label;
}

std::vector<std::vector<int>> groups_of(const std::vector<int>& label, const std::vector<int>& members) {
  std::map<int, std::vector<int>> by;
  for (std::size_t k = 0; k < members.size(); ++k) by[label[k]].push_back(members[k]);
  std::vector<std::vector<int>> out;
  for (auto& [l, g] : by) {
    if (g.size() > 1) out.push_back(g);
  }
  return out;
}

class Problem {
 public:
  Problem(const std::vector<Item>& items, double omega) : omega_(omega) {
    const auto n = static_cast<Eigen::Index>(items.size() * kVars);
    z0_.resize(n);
    Q_ = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t i = 0; i < items.size(); ++i) {
      const auto b = static_cast<Eigen::Index>(i * kVars);
      z0_.segment<4>(b) << items[i].x, items[i].y, items[i].w, items[i].h;
      // Eq. (6): omega (dx + dw/2)^2 + omega (dy + dh/2)^2 + (1 - omega) (dw^2 + dh^2).
      for (const auto& [p, s] : {std::pair{X, W}, std::pair{Y, H}}) {
        Q_(b + p, b + p) += omega_;
        Q_(b + p, b + s) += 0.5 * omega_;
        Q_(b + s, b + p) += 0.5 * omega_;
        Q_(b + s, b + s) += 0.25 * omega_ + (1.0 - omega_);
      }
    }
    z_ = z0_;
  }

  // Adds `c` when a layout under every accepted constraint plus `c` keeps the bounds of the
  // constrained sizes: a size pushed past its bound is held there and the rest re-solved
  // (an active set), a few times; a constraint that still cannot be met conflicts.
  bool try_add(const Constraint& c, const std::vector<Bound>& bounds) {
    accepted_.push_back(c);
    for (const auto& [v, coef] : c.terms) constrained_.insert(v);
    std::vector<std::pair<int, double>> held;
    for (int round = 0; round < kActiveSetRounds; ++round) {
      const Eigen::VectorXd z = solve(held);
      if (!z.allFinite()) break;
      bool violated = false;
      for (const Bound& b : bounds) {
        if (!constrained_.count(b.var)) continue;
        if (z(b.var) < b.lo - 1e-9 || z(b.var) > b.hi + 1e-9) {
          held.emplace_back(b.var, std::clamp(z(b.var), b.lo, b.hi));
          violated = true;
        }
      }
      if (!violated && satisfied(z, held)) {
        z_ = z;
        holds_ = held;
        return true;
      }
    }
    accepted_.pop_back();
    constrained_.clear();
    for (const auto& a : accepted_) {
      for (const auto& [v, coef] : a.terms) constrained_.insert(v);
    }
    return false;
  }

  // Keeps a variable where it was (a door's sill is the floor).
  void pin(int v) { Q_(v, v) += kPinWeight; }

  const Eigen::VectorXd& solution() const { return z_; }

 private:
  // min (z - z0)' Q (z - z0) s.t. A z = 0: the KKT system, solved by complete orthogonal
  // decomposition (chained constraints may be redundant).
  Eigen::VectorXd solve(const std::vector<std::pair<int, double>>& held) const {
    const Eigen::Index n = z0_.size(), m = static_cast<Eigen::Index>(accepted_.size()), h = static_cast<Eigen::Index>(held.size());
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + m + h, n + m + h);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + m + h);
    K.topLeftCorner(n, n) = 2.0 * Q_;
    rhs.head(n) = 2.0 * Q_ * z0_;
    for (Eigen::Index r = 0; r < m; ++r) {
      for (const auto& [var, coef] : accepted_[static_cast<std::size_t>(r)].terms) {
        K(n + r, var) += coef;
        K(var, n + r) += coef;
      }
    }
    for (Eigen::Index r = 0; r < h; ++r) {
      const auto& [var, value] = held[static_cast<std::size_t>(r)];
      K(n + m + r, var) = 1.0;
      K(var, n + m + r) = 1.0;
      rhs(n + m + r) = value;
    }
    const Eigen::VectorXd sol = K.completeOrthogonalDecomposition().solve(rhs);
    return sol.head(n);
  }

  // Every accepted constraint and every held size met (redundant rows solve in the least-
  // squares sense, so an inconsistent set shows here).
  bool satisfied(const Eigen::VectorXd& z, const std::vector<std::pair<int, double>>& held) const {
    for (const Constraint& c : accepted_) {
      double r = 0;
      for (const auto& [var, coef] : c.terms) r += coef * z(var);
      if (std::abs(r) > 1e-6) return false;
    }
    for (const auto& [var, value] : held) {
      if (std::abs(z(var) - value) > 1e-6) return false;
    }
    return true;
  }

  double omega_;
  Eigen::VectorXd z0_, z_;
  Eigen::MatrixXd Q_;
  std::vector<Constraint> accepted_;
  std::set<int> constrained_;
  std::vector<std::pair<int, double>> holds_;
};

int var(int item, Var v) { return item * kVars + v; }

double rmse(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - mean) * (x - mean);
  return std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace

RegularisationReport regularise_openings(BuildingModel& model, const RegularisationConfig& config) {
  RegularisationReport report;
  const double sigma = std::max(0.001, model.noise_sigma);
  std::vector<double> scatter;
  for (const Opening& o : model.openings) {
    if (o.edge_scatter > 0) scatter.push_back(o.edge_scatter);
  }
  std::sort(scatter.begin(), scatter.end());
  const double edge_scatter = scatter.empty() ? opening_cell_size(model) : scatter[scatter.size() / 2];
  report.bandwidth = config.bandwidth > 0 ? config.bandwidth : std::max({kMinBandwidth, 4.0 * sigma, 3.0 * edge_scatter});
  const double alpha = report.bandwidth;
  if (model.openings.size() < 2) return report;

  // Facades: walls on one plane (parallel normals, offsets within the bandwidth).
  std::map<std::string, int> wall_index;
  for (std::size_t k = 0; k < model.walls.size(); ++k) wall_index[model.walls[k].id] = static_cast<int>(k);
  std::vector<int> facade_of(model.walls.size(), -1);
  std::vector<int> facade_lead;
  for (std::size_t k = 0; k < model.walls.size(); ++k) {
    const Wall& a = model.walls[k];
    for (std::size_t f = 0; f < facade_lead.size() && facade_of[k] < 0; ++f) {
      const Wall& b = model.walls[static_cast<std::size_t>(facade_lead[f])];
      const Eigen::Vector2d na = a.plane.head<2>().normalized(), nb = b.plane.head<2>().normalized();
      const double offset = std::abs(nb.dot(0.5 * (a.start + a.end)) + b.plane.w() / b.plane.head<2>().norm());
      if (na.dot(nb) > std::cos(2.0 * M_PI / 180.0) && offset < alpha) facade_of[k] = static_cast<int>(f);
    }
    if (facade_of[k] < 0) {
      facade_of[k] = static_cast<int>(facade_lead.size());
      facade_lead.push_back(static_cast<int>(k));
    }
  }
  std::vector<Item> items;
  for (Opening& o : model.openings) {
    const auto it = wall_index.find(o.wall);
    if (it == wall_index.end()) continue;
    const Wall& w = model.walls[static_cast<std::size_t>(it->second)];
    const Wall& lead = model.walls[static_cast<std::size_t>(facade_lead[static_cast<std::size_t>(facade_of[static_cast<std::size_t>(it->second)])])];
    const Eigen::Vector2d dir = (lead.end - lead.start).normalized();
    Item item;
    item.opening = &o;
    item.wall = it->second;
    item.facade = facade_of[static_cast<std::size_t>(it->second)];
    item.x = dir.dot(w.start) + o.u0;
    item.y = wall_floor_z(model, w) + o.v0;
    item.w = o.width();
    item.h = o.height();
    o.constraints.clear();
    items.push_back(item);
  }
  Problem problem(items, config.omega);
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (items[i].opening->type != Opening::Type::window) problem.pin(var(static_cast<int>(i), Y));
  }
  std::vector<Bound> bounds;
  const auto name = [&](int i) { return items[static_cast<std::size_t>(i)].opening->id; };
  const auto add = [&](const Constraint& c) {
    if (problem.try_add(c, bounds)) {
      report.applied.push_back(c.text);
      for (int i : c.items) items[static_cast<std::size_t>(i)].opening->constraints.push_back(c.text);
    } else {
      report.dropped.push_back(c.text);
    }
  };
  std::map<Opening::Type, std::vector<int>> by_type;
  for (std::size_t i = 0; i < items.size(); ++i) by_type[items[i].opening->type].push_back(static_cast<int>(i));

  // Same shape, storey-wide per type: clusters of (w, h); sizes bounded by mean +- 2 RMSE.
  for (const auto& [type, members] : by_type) {
    std::vector<Eigen::VectorXd> shapes;
    for (int i : members) shapes.push_back(Eigen::Vector2d(items[static_cast<std::size_t>(i)].w, items[static_cast<std::size_t>(i)].h));
    for (const auto& g : groups_of(mean_shift(shapes, alpha), members)) {
      for (const Var v : {W, H}) {
        std::vector<double> values;
        for (int i : g) values.push_back(v == W ? items[static_cast<std::size_t>(i)].w : items[static_cast<std::size_t>(i)].h);
        const double mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
        const double spread = 2.0 * std::max(rmse(values), 0.001);
        for (int i : g) bounds.push_back({var(i, v), mean - spread, mean + spread});
      }
      for (std::size_t k = 1; k < g.size(); ++k) {
        add({{{var(g[k - 1], W), 1.0}, {var(g[k], W), -1.0}}, "same width " + name(g[k - 1]) + " " + name(g[k]), {g[k - 1], g[k]}});
        add({{{var(g[k - 1], H), 1.0}, {var(g[k], H), -1.0}}, "same height " + name(g[k - 1]) + " " + name(g[k]), {g[k - 1], g[k]}});
      }
    }
  }
  // Same alignment, storey-wide per type: sill heights, head heights; left edges per facade.
  for (const auto& [type, members] : by_type) {
    for (const bool head : {false, true}) {
      std::vector<Eigen::VectorXd> level;
      for (int i : members) {
        const Item& it = items[static_cast<std::size_t>(i)];
        level.push_back(Eigen::VectorXd::Constant(1, head ? it.y + it.h : it.y));
      }
      for (const auto& g : groups_of(mean_shift(level, alpha), members)) {
        for (std::size_t k = 1; k < g.size(); ++k) {
          Constraint c;
          c.terms = {{var(g[k - 1], Y), 1.0}, {var(g[k], Y), -1.0}};
          if (head) c.terms.insert(c.terms.end(), {{var(g[k - 1], H), 1.0}, {var(g[k], H), -1.0}});
          c.text = std::string(head ? "head aligned " : "sill aligned ") + name(g[k - 1]) + " " + name(g[k]);
          c.items = {g[k - 1], g[k]};
          if (type == Opening::Type::window || head) add(c);
        }
      }
    }
  }
  std::map<int, std::vector<int>> by_facade, by_wall;
  for (std::size_t i = 0; i < items.size(); ++i) {
    by_facade[items[i].facade].push_back(static_cast<int>(i));
    by_wall[items[i].wall].push_back(static_cast<int>(i));
  }
  for (const auto& [f, members] : by_facade) {
    std::vector<Eigen::VectorXd> left;
    for (int i : members) left.push_back(Eigen::VectorXd::Constant(1, items[static_cast<std::size_t>(i)].x));
    for (const auto& g : groups_of(mean_shift(left, alpha), members)) {
      for (std::size_t k = 1; k < g.size(); ++k) {
        add({{{var(g[k - 1], X), 1.0}, {var(g[k], X), -1.0}}, "left edges aligned " + name(g[k - 1]) + " " + name(g[k]), {g[k - 1], g[k]}});
      }
    }
  }
  // Same spacing between consecutive openings of one wall, integer multiples of the smallest.
  for (auto& wall_members : by_wall) {
    std::vector<int>& members = wall_members.second;  // a named reference: lambdas below capture it (clang < 16 cannot capture bindings)
    if (members.size() < 3) continue;
    std::sort(members.begin(), members.end(), [&](int a, int b) { return items[static_cast<std::size_t>(a)].x < items[static_cast<std::size_t>(b)].x; });
    std::vector<Eigen::VectorXd> gaps;
    std::vector<int> pair_index;
    for (std::size_t k = 1; k < members.size(); ++k) {
      gaps.push_back(Eigen::VectorXd::Constant(1, items[static_cast<std::size_t>(members[k])].x - items[static_cast<std::size_t>(members[k - 1])].x));
      pair_index.push_back(static_cast<int>(k));
    }
    const std::vector<int> label = mean_shift(gaps, alpha);
    std::map<int, std::vector<int>> clusters;  // label -> indices into gaps
    for (std::size_t k = 0; k < gaps.size(); ++k) clusters[label[k]].push_back(static_cast<int>(k));
    // The unit: the cluster of the smallest mean spacing.
    int unit_label = label[0];
    double unit = 1e30;
    std::map<int, double> mean_of;
    for (const auto& [l, ks] : clusters) {
      double m = 0;
      for (int k : ks) m += gaps[static_cast<std::size_t>(k)](0) / static_cast<double>(ks.size());
      mean_of[l] = m;
      if (m < unit) {
        unit = m;
        unit_label = l;
      }
    }
    const int ref = clusters[unit_label].front();
    const auto gap_terms = [&](int k, double scale) {
      const int a = members[static_cast<std::size_t>(k)], b = members[static_cast<std::size_t>(k + 1)];
      return std::vector<std::pair<int, double>>{{var(b, X), scale}, {var(a, X), -scale}};
    };
    const auto gap_name = [&](int k) { return name(members[static_cast<std::size_t>(k)]) + "-" + name(members[static_cast<std::size_t>(k + 1)]); };
    for (const auto& [l, ks] : clusters) {
      const double ratio = mean_of[l] / unit;
      const double multiple = std::round(ratio);
      if (std::abs(ratio - multiple) * unit > alpha) continue;  // not a multiple of the unit
      for (int k : ks) {
        if (k == ref) continue;
        Constraint c;
        c.terms = gap_terms(k, 1.0);
        for (const auto& t : gap_terms(ref, -multiple)) c.terms.push_back(t);
        c.text = "spacing " + gap_name(k) + " = " + (multiple == 1.0 ? "" : std::to_string(static_cast<int>(multiple)) + " x ") + gap_name(ref);
        c.items = {members[static_cast<std::size_t>(k)], members[static_cast<std::size_t>(k + 1)], members[static_cast<std::size_t>(ref)],
                   members[static_cast<std::size_t>(ref + 1)]};
        add(c);
      }
    }
  }
  // The regularised layout back into wall coordinates.
  const Eigen::VectorXd& z = problem.solution();
  for (std::size_t i = 0; i < items.size(); ++i) {
    Opening& o = *items[i].opening;
    const auto b = static_cast<Eigen::Index>(i * kVars);
    const double dx = z(b + X) - items[i].x, dy = z(b + Y) - items[i].y;
    o.u0 += dx;
    o.v0 += dy;
    o.u1 = o.u0 + z(b + W);
    o.v1 = o.v0 + z(b + H);
  }
  for (const auto& d : report.dropped) model.notes.push_back("regularisation: " + d + " dropped (it would move a size outside its cluster's 2 sigma)");
  cut_openings_into_breps(model);
  return report;
}

}  // namespace tlsbim::proc
