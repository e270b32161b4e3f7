#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include "advplan/planning/discriminator_cost.hpp"
#include "advplan/planning/ompl_baseline.hpp"
#include "advplan/planning/rrt_star.hpp"
#include "numpy_io.hpp"

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <thread>

namespace py = pybind11;
using namespace advplan;
using namespace advplan::bindings;

namespace {

/// A cost written in Python: called with the batch's prefixes as a list of (length, dof) arrays;
/// returns one cost-to-come per prefix. Slow (the GIL, copies): for prototyping.
class PythonCost final : public Cost {
 public:
  PythonCost(py::function fn, std::string name, int dof) : fn_(std::move(fn)), name_(std::move(name)), dof_(dof) {
    if (dof < 0) throw py::value_error("PythonCost: dof must be ≥ 0 (0: states of any size), got " + std::to_string(dof));
  }
  ~PythonCost() override {
    py::gil_scoped_acquire gil;
    fn_ = py::function();
  }
  std::string name() const override { return name_; }
  int dof() const override { return dof_; }
  void evaluate(const PrefixBatch& batch, double* out) const override {
    py::gil_scoped_acquire gil;
    py::list prefixes;
    for (int i = 0; i < batch.size(); ++i) prefixes.append(py::array_t<double>(py::cast(RowMatrixXd(batch.states(i)))));
    const ArrayD costs = py::cast<ArrayD>(fn_(prefixes));
    if (costs.ndim() != 1 || costs.shape(0) != batch.size()) {
      throw std::invalid_argument("PythonCost '" + name_ + "': expected " + std::to_string(batch.size()) +
                                  " costs (one per prefix), got shape " + shape_string(costs));
    }
    for (int i = 0; i < batch.size(); ++i) out[i] = costs.data()[i];
  }

 private:
  py::function fn_;
  std::string name_;
  int dof_;
};

/// A flag any thread may raise to stop the plans it was given to (Python's StopToken).
class StopToken {
 public:
  void stop() { stopped_ = true; }
  bool stopped() const { return stopped_.load(std::memory_order_relaxed); }

 private:
  std::atomic<bool> stopped_{false};
};

/// The stop condition of a plan called from Python: the caller's StopToken, and Ctrl-C. Python runs
/// signal handlers only in the main thread, with the GIL; the planners release the GIL, so the
/// thread that called (the one that polls in plan_many as well) takes it back every 20 ms to run
/// them. A handler that raises (KeyboardInterrupt) stops the plan; rethrow() then raises it.
/// Made, and rethrow() called, with the GIL held.
class InterruptWatch {
 public:
  explicit InterruptWatch(std::shared_ptr<StopToken> token) : token_(std::move(token)) {}

  StopCondition condition() {
    return [this] {
      if (interrupted_.load(std::memory_order_relaxed) || (token_ && token_->stopped())) return true;
      if (std::this_thread::get_id() != caller_) return false;
      const auto now = std::chrono::steady_clock::now();
      if (now - last_check_ < std::chrono::milliseconds(20)) return false;
      last_check_ = now;
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() == 0) return false;
      error_.emplace();  // takes the raised exception out of Python's error indicator
      interrupted_ = true;
      return true;
    };
  }
  void rethrow() {
    if (error_) {
      py::error_already_set error = std::move(*error_);
      error_.reset();
      throw error;
    }
  }

 private:
  std::shared_ptr<StopToken> token_;
  std::thread::id caller_ = std::this_thread::get_id();
  std::chrono::steady_clock::time_point last_check_ = std::chrono::steady_clock::now();
  std::atomic<bool> interrupted_{false};
  std::optional<py::error_already_set> error_;
};

/// Runs `plan` with the GIL released under an InterruptWatch, then raises what a signal handler raised.
template <typename Plan>
auto interruptible(const std::shared_ptr<StopToken>& token, Plan&& plan) {
  InterruptWatch watch(token);
  const StopCondition stop = watch.condition();
  auto result = [&] {
    py::gil_scoped_release release;
    return plan(stop);
  }();
  watch.rethrow();
  return result;
}

RowMatrixXd as_goals(const ArrayD& goals, py::ssize_t dof) {
  if (goals.ndim() == 1) return RowMatrixXd(as_vector(goals, "goals", dof).transpose());
  return RowMatrixXd(as_matrix(goals, "goals", dof));
}

py::array_t<double> history_array(const std::vector<CostSample>& history) {
  py::array_t<double> out({static_cast<py::ssize_t>(history.size()), py::ssize_t{3}});
  auto view = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < history.size(); ++i) {
    view(i, 0) = static_cast<double>(history[i].iteration);
    view(i, 1) = history[i].time_s;
    view(i, 2) = history[i].cost;
  }
  return out;
}

Phi parse_phi(const std::string& phi) {
  if (phi != "neg_log" && phi != "one_minus") throw py::value_error("phi must be 'neg_log' or 'one_minus', got '" + phi + "'");
  return phi == "neg_log" ? Phi::NegLog : Phi::OneMinus;
}

}  // namespace

void bind_planning(py::module_& m) {
  py::class_<Cost, std::shared_ptr<Cost>>(m, "Cost", "An objective over paths; a node's cost-to-come may depend on its whole path.")
      .def_property_readonly("name", &Cost::name)
      .def_property_readonly("is_additive", &Cost::is_additive, "True when the cost is a sum of edge costs.")
      .def_property_readonly("length_lower_bound", &Cost::length_lower_bound,
                             "c with cost(path) ≥ c · joint-space length for every path (0: none known); c > 0 enables "
                             "informed sampling.")
      .def_property_readonly("is_non_negative", &Cost::is_non_negative, "True when no path costs less than zero.")
      .def_property_readonly("is_symmetric", &Cost::is_symmetric,
                             "True when an edge costs the same, to the bit, in both directions (the planner then prices it once).")
      .def_property_readonly("feature_size", &Cost::feature_size)
      .def_property_readonly("dof", &Cost::dof,
                             "How many joint values a state has for this cost (0: any); the planners refuse a problem "
                             "whose robot differs.")
      .def(
          "evaluate_path",
          [](const Cost& cost, const ArrayD& path) {
            return cost.evaluate_path(as_matrix(path, "path", cost.dof() == 0 ? -1 : cost.dof()));
          },
          py::arg("path"), "The cost of a whole path (N, dof): what a plan's reported cost must equal.");
  py::class_<JointPathLength, Cost, std::shared_ptr<JointPathLength>>(m, "JointPathLength",
                                                                       "Σ ‖s_{i+1} − s_i‖ in joint space (rad).")
      .def(py::init<int>(), py::arg("dof"));
  py::class_<CartesianPathLength, Cost, std::shared_ptr<CartesianPathLength>>(
      m, "CartesianPathLength", "Length of the paths of key links in the model frame, summed over the links (m).")
      .def(py::init<std::shared_ptr<const RobotModel>, const std::vector<std::string>&>(), py::arg("robot"), py::arg("links"));
  py::class_<WeightedSumCost, Cost, std::shared_ptr<WeightedSumCost>>(m, "WeightedSumCost", "Σ weight · cost.")
      .def(py::init<std::vector<std::pair<double, std::shared_ptr<const Cost>>>>(), py::arg("terms"),
           "terms: a list of (weight, cost) pairs.");
  py::class_<DiscriminatorCost, Cost, std::shared_ptr<DiscriminatorCost>>(m, "DiscriminatorCost", R"doc(
The adversarial cost: a node's cost-to-come is φ(D(r(path from the root))), φ = −log D ("neg_log",
the default) or 1 − D ("one_minus"); given a list of networks, the mean of their φ (an ensemble).
Key points are cached per node; each batch of candidate prefixes is encoded once and scored in one
forward pass per network. Combine it with path length through WeightedSumCost.

Key points match the network's by link name; roles=["shoulder", "elbow", "wrist"] (one per key link
of the encoder, in order) matches them by the roles the network was trained with instead (its
metadata's key_roles), to carry a network to another arm deliberately.)doc")
      .def(py::init([](std::shared_ptr<MotionEncoder> encoder, std::shared_ptr<DiscriminatorNetwork> network,
                       const std::string& phi, std::vector<std::string> roles) {
             return std::make_shared<DiscriminatorCost>(std::move(encoder), std::move(network), parse_phi(phi), std::move(roles));
           }),
           py::arg("encoder"), py::arg("network"), py::arg("phi") = "neg_log", py::kw_only(),
           py::arg("roles") = std::vector<std::string>{})
      .def(py::init([](std::shared_ptr<MotionEncoder> encoder, const std::vector<std::shared_ptr<DiscriminatorNetwork>>& networks,
                       const std::string& phi, std::vector<std::string> roles) {
             return std::make_shared<DiscriminatorCost>(
                 std::move(encoder), std::vector<std::shared_ptr<const DiscriminatorNetwork>>(networks.begin(), networks.end()),
                 parse_phi(phi), std::move(roles));
           }),
           py::arg("encoder"), py::arg("networks"), py::arg("phi") = "neg_log", py::kw_only(),
           py::arg("roles") = std::vector<std::string>{})
      .def_property_readonly("networks", &DiscriminatorCost::networks, "How many networks the mean φ is over.")
      .def_property_readonly("roles", &DiscriminatorCost::roles,
                             "The roles the key points were matched by ([] when matched by link name).")
      .def_property_readonly("phi", [](const DiscriminatorCost& c) { return c.phi() == Phi::NegLog ? "neg_log" : "one_minus"; });
  py::class_<PythonCost, Cost, std::shared_ptr<PythonCost>>(m, "PythonCost", R"doc(
A path-dependent cost written in Python, for prototyping: fn(prefixes) gets a list of (length, dof)
arrays (each a path from the root) and returns one cost-to-come per prefix. Slow: every call takes
the GIL and copies, so plans with it run one at a time whatever the thread count. dof: the joints
a state has (checked against the problem's robot); 0, the default, takes any.)doc")
      .def(py::init<py::function, std::string, int>(), py::arg("fn"), py::arg("name") = "python", py::kw_only(),
           py::arg("dof") = 0);

  py::class_<RrtStarSettings>(m, "RrtStarSettings", "Settings of RrtStar; keyword arguments set fields.")
      .def(py::init([](const py::kwargs& kwargs) { return settings_from_kwargs<RrtStarSettings>(kwargs, "RrtStarSettings"); }))
      .def_readwrite("max_iterations", &RrtStarSettings::max_iterations)
      .def_readwrite("max_time_s", &RrtStarSettings::max_time_s, "Wall-clock budget, seconds (inf: iterations only).")
      .def_readwrite("range", &RrtStarSettings::range, "Longest edge added in one step, joint-space norm.")
      .def_readwrite("goal_bias", &RrtStarSettings::goal_bias)
      .def_property(
          "neighbour_rule", [](const RrtStarSettings& s) { return std::string(to_string(s.neighbour_rule)); },
          [](RrtStarSettings& s, const std::string& name) {
            for (auto rule : {NeighbourRule::KNearest, NeighbourRule::ShrinkingRadius, NeighbourRule::FixedRadius}) {
              if (name == to_string(rule)) {
                s.neighbour_rule = rule;
                return;
              }
            }
            throw py::value_error("neighbour_rule must be 'k_nearest', 'shrinking_radius' or 'fixed_radius', got '" + name + "'");
          },
          "Choose-parent and rewiring candidates: 'shrinking_radius' (default; within rewire_factor · γ · (ln n / n)^(1/d), "
          "γ from the joint-limit box as OMPL computes it), 'k_nearest' (the ⌈k_rrt · ln n⌉ nearest, however far) or "
          "'fixed_radius' (within neighbour_radius, at most ⌈k_rrt · ln n⌉).")
      .def_readwrite("k_rrt", &RrtStarSettings::k_rrt,
                     "k = ⌈k_rrt · ln n⌉ (k_nearest, fixed_radius); 0: rewire_factor · 2^(d+1) · e · (1 + 1/d), OMPL's.")
      .def_readwrite("max_neighbours", &RrtStarSettings::max_neighbours, "A cap on the neighbours under any rule; 0: none.")
      .def_readwrite("neighbour_radius", &RrtStarSettings::neighbour_radius, "fixed_radius's connection radius (joint-space norm).")
      .def_readwrite("rewire_factor", &RrtStarSettings::rewire_factor,
                     "The factor over the theorems' constants: shrinking_radius's γ and the automatic k_rrt.")
      .def_readwrite("informed_sampling", &RrtStarSettings::informed_sampling,
                     "Once a solution exists, sample only where a cheaper one can pass (costs with a length_lower_bound).")
      .def_readwrite("goal_connect", &RrtStarSettings::goal_connect,
                     "Steer toward a goal sample over the following iterations until reached or blocked (RRT-Connect's "
                     "greedy extension); off: one step per goal sample.")
      .def_readwrite("connect_first", &RrtStarSettings::connect_first,
                     "Find a first solution with RRT-Connect (a tree from the start, one from the goals) and plant its "
                     "path in the RRT* tree before RRT* starts; its iterations and time count toward the budget.")
      .def_readwrite("shortcut_attempts", &RrtStarSettings::shortcut_attempts,
                     "Random shortcuts of the best path tried after the search, kept where the objective goes down.")
      .def_readwrite("rewire", &RrtStarSettings::rewire)
      .def_readwrite("resolution", &RrtStarSettings::resolution, "Motion checking step, joint-space norm.")
      .def_readwrite("seed", &RrtStarSettings::seed)
      .def_readwrite("stop_at_first_solution", &RrtStarSettings::stop_at_first_solution)
      .def_readwrite("approximate_solutions", &RrtStarSettings::approximate_solutions)
      .def_readwrite("check_tree_every", &RrtStarSettings::check_tree_every,
                     "Check the tree's links and every up-to-date node cost every N iterations (0: never; for tests).");
  py::enum_<PlanStatus>(m, "PlanStatus")
      .value("invalid_start", PlanStatus::InvalidStart)
      .value("invalid_goal", PlanStatus::InvalidGoal)
      .value("time_limit", PlanStatus::TimeLimit)
      .value("iteration_limit", PlanStatus::IterationLimit)
      .value("approximate", PlanStatus::Approximate)
      .value("exact", PlanStatus::Exact)
      .value("stopped", PlanStatus::Stopped);
  py::class_<StopToken, std::shared_ptr<StopToken>>(m, "StopToken", R"doc(
Stops the plans it is passed to (RrtStar.solve, plan_many, ompl_plan) from any thread: stop() makes
each return what it has found within an iteration (PlanResult.stopped; status 'stopped' without a
solution), and plan_many start no further query. Ctrl-C stops a plan without one, and raises
KeyboardInterrupt.)doc")
      .def(py::init<>())
      .def("stop", &StopToken::stop, "Ask the plans to stop (thread-safe; for good).")
      .def_property_readonly("stopped", &StopToken::stopped);
  py::class_<PlanStats>(m, "PlanStats")
      .def_readonly("iterations", &PlanStats::iterations)
      .def_readonly("nodes", &PlanStats::nodes)
      .def_readonly("states_checked", &PlanStats::states_checked,
                    "Configurations whose verdict a check used, motions included (a motion stops at its first "
                    "colliding state).")
      .def_readonly("motion_checks", &PlanStats::motion_checks)
      .def_readonly("cost_evaluations", &PlanStats::cost_evaluations)
      .def_readonly("cost_batches", &PlanStats::cost_batches)
      .def_readonly("rewires", &PlanStats::rewires)
      .def_readonly("informed_samples", &PlanStats::informed_samples, "Samples drawn from the informed set.")
      .def_readonly("shortcuts", &PlanStats::shortcuts, "Shortcuts of the best path kept.")
      .def_readonly("stale_marked", &PlanStats::stale_marked,
                    "Descendants marked stale by rewires: what an eager scheme would recompute.")
      .def_readonly("cost_recomputations", &PlanStats::cost_recomputations,
                    "Stale costs actually recomputed, lazily, before they were next compared.")
      .def_readonly("valid_goals", &PlanStats::valid_goals)
      .def_readonly("time_s", &PlanStats::time_s)
      .def_readonly("time_nearest_s", &PlanStats::time_nearest_s)
      .def_readonly("time_collision_s", &PlanStats::time_collision_s)
      .def_readonly("time_cost_s", &PlanStats::time_cost_s, "Scoring prefixes (the network, for a DiscriminatorCost); additive edge costs are not timed.")
      .def_readonly("time_features_s", &PlanStats::time_features_s, "Per-node features (key-point forward kinematics).")
      .def_readonly("time_shortcut_s", &PlanStats::time_shortcut_s, "The shortcutting post-step.")
      .def(py::pickle(  // results travel between processes (Ray workers)
          [](const PlanStats& s) {
            return py::make_tuple(s.iterations, s.nodes, s.states_checked, s.motion_checks, s.cost_evaluations, s.cost_batches,
                                  s.rewires, s.stale_marked, s.cost_recomputations, s.valid_goals, s.time_s, s.time_nearest_s,
                                  s.time_collision_s, s.time_cost_s, s.time_features_s, s.informed_samples, s.shortcuts, s.time_shortcut_s);
          },
          [](const py::tuple& t) {
            if (t.size() != 18) throw py::value_error("PlanStats: bad pickled state");
            PlanStats s;
            s.iterations = t[0].cast<long long>();
            s.nodes = t[1].cast<long long>();
            s.states_checked = t[2].cast<long long>();
            s.motion_checks = t[3].cast<long long>();
            s.cost_evaluations = t[4].cast<long long>();
            s.cost_batches = t[5].cast<long long>();
            s.rewires = t[6].cast<long long>();
            s.stale_marked = t[7].cast<long long>();
            s.cost_recomputations = t[8].cast<long long>();
            s.valid_goals = t[9].cast<int>();
            s.time_s = t[10].cast<double>();
            s.time_nearest_s = t[11].cast<double>();
            s.time_collision_s = t[12].cast<double>();
            s.time_cost_s = t[13].cast<double>();
            s.time_features_s = t[14].cast<double>();
            s.informed_samples = t[15].cast<long long>();
            s.shortcuts = t[16].cast<long long>();
            s.time_shortcut_s = t[17].cast<double>();
            return s;
          }));
  py::class_<PlanResult>(m, "PlanResult")
      .def_readonly("status", &PlanResult::status)
      .def_property_readonly("path", [](const PlanResult& r) { return r.path; }, "(N, dof), start first; empty without a solution.")
      .def_readonly("cost", &PlanResult::cost)
      .def_readonly("goal_index", &PlanResult::goal_index, "Row of the goal set reached, or -1.")
      .def_readonly("stopped", &PlanResult::stopped,
                    "True when a StopToken (or Ctrl-C) ended the search before its budget: the path, if any, is the "
                    "best found so far.")
      .def_readonly("stats", &PlanResult::stats)
      .def_property_readonly("cost_history", [](const PlanResult& r) { return history_array(r.cost_history); },
                             "(M, 3): iteration, seconds, best cost, at each improvement.")
      .def(py::pickle(
          [](const PlanResult& r) {
            std::vector<std::tuple<long long, double, double>> history;
            for (const auto& h : r.cost_history) history.emplace_back(h.iteration, h.time_s, h.cost);
            return py::make_tuple(static_cast<int>(r.status), r.path, r.cost, r.goal_index, r.stats, history, r.stopped);
          },
          [](const py::tuple& t) {
            if (t.size() != 7) throw py::value_error("PlanResult: bad pickled state");
            PlanResult r;
            const int status = t[0].cast<int>();
            if (status < 0 || status > static_cast<int>(PlanStatus::Stopped)) throw py::value_error("PlanResult: bad pickled status");
            r.status = static_cast<PlanStatus>(status);
            r.path = t[1].cast<RowMatrixXd>();
            r.cost = t[2].cast<double>();
            r.goal_index = t[3].cast<int>();
            r.stats = t[4].cast<PlanStats>();
            for (const auto& [iteration, time_s, cost] : t[5].cast<std::vector<std::tuple<long long, double, double>>>()) {
              r.cost_history.push_back({iteration, time_s, cost});
            }
            r.stopped = t[6].cast<bool>();
            return r;
          }))
      .def("__repr__", [](const PlanResult& r) {
        return "<PlanResult " + std::string(to_string(r.status)) + ", cost " + std::to_string(r.cost) + ", " +
               std::to_string(r.path.rows()) + " states, " + std::to_string(r.stats.iterations) + " iterations>";
      });
  py::class_<PlanningProblem>(m, "PlanningProblem", "A start, a goal set and a cost in a CollisionWorld.")
      .def(py::init([](std::shared_ptr<CollisionWorld> world, const ArrayD& start, const ArrayD& goals, double goal_tolerance,
                       std::shared_ptr<Cost> cost, const std::optional<ArrayD>& goal_costs) {
             if (!world) throw py::value_error("world is None");
             const py::ssize_t dof = world->robot().dof();
             PlanningProblem problem;
             problem.start = as_vector(start, "start", dof);
             problem.goals = as_goals(goals, dof);
             problem.goal_tolerance = goal_tolerance;
             problem.world = std::move(world);
             problem.cost = std::move(cost);
             if (goal_costs) problem.goal_costs = as_vector(*goal_costs, "goal_costs", problem.goals.rows());
             return problem;
           }),
           py::arg("world"), py::arg("start"), py::arg("goals"), py::kw_only(), py::arg("goal_tolerance") = 0.01,
           py::arg("cost") = nullptr, py::arg("goal_costs") = py::none(),
           "start (dof,); goals (G, dof) or (dof,); cost None means joint-space path length; goal_costs (G,) a terminal "
           "cost per goal (finite, ≥ 0) added to a solution reaching it, so the planner weighs which goal to reach.")
      .def_property_readonly("start", [](const PlanningProblem& p) { return p.start; })
      .def_property_readonly("goals", [](const PlanningProblem& p) { return p.goals; })
      .def_readonly("goal_tolerance", &PlanningProblem::goal_tolerance)
      .def_property_readonly("goal_costs", [](const PlanningProblem& p) { return p.goal_costs; })
      .def_property_readonly("world", [](const PlanningProblem& p) { return std::const_pointer_cast<CollisionWorld>(p.world); })
      .def_property_readonly("cost", [](const PlanningProblem& p) { return std::const_pointer_cast<Cost>(p.cost); });
  py::class_<RrtStar>(m, "RrtStar", "RRT* for path-dependent costs (see the README).")
      .def(py::init<RrtStarSettings>(), py::arg_v("settings", RrtStarSettings(), "RrtStarSettings()"))
      .def_property_readonly("settings", &RrtStar::settings)
      .def(
          "solve",
          [](const RrtStar& planner, const PlanningProblem& problem, const std::shared_ptr<StopToken>& stop) {
            return interruptible(stop, [&](const StopCondition& condition) { return planner.solve(problem, condition); });
          },
          py::arg("problem"), py::kw_only(), py::arg("stop") = nullptr,
          "Plans one query. stop: a StopToken that ends the search early (it returns what it has); Ctrl-C raises "
          "KeyboardInterrupt within about 20 ms.");
  m.def(
      "plan_many",
      [](const std::vector<PlanningProblem>& problems, const RrtStarSettings& settings, int threads,
         std::uint64_t first_index, const std::shared_ptr<StopToken>& stop) {
        return interruptible(stop, [&](const StopCondition& condition) {
          return plan_many(problems, settings, threads, first_index, condition);
        });
      },
      py::arg("problems"), py::arg("settings"), py::arg("threads") = 2, py::arg("first_index") = 0, py::kw_only(),
      py::arg("stop") = nullptr,
      "Plans every problem on `threads` threads; query i is seeded with derive_seed(settings.seed, first_index + i), so "
      "results depend neither on the thread count nor on how a list of queries is split into calls. stop: a StopToken "
      "(running queries return what they have, the rest come back 'stopped'); Ctrl-C raises KeyboardInterrupt within "
      "about 20 ms.");
  m.def("derive_seed", &derive_seed, py::arg("base_seed"), py::arg("index"));
  m.def(
      "ompl_plan",
      [](const PlanningProblem& problem, const RrtStarSettings& settings, const std::string& planner,
         const std::shared_ptr<StopToken>& stop) {
        OmplPlanner which = OmplPlanner::RRTstar;
        bool known = false;
        for (auto p : {OmplPlanner::RRTstar, OmplPlanner::BITstar, OmplPlanner::RRTConnect}) {
          if (planner == to_string(p)) {
            which = p;
            known = true;
          }
        }
        if (!known) throw py::value_error("planner must be 'rrtstar', 'bitstar' or 'rrtconnect', got '" + planner + "'");
        return interruptible(stop, [&](const StopCondition& condition) { return solve_with_ompl(problem, settings, which, condition); });
      },
      py::arg("problem"), py::arg("settings"), py::arg("planner") = "rrtstar", py::kw_only(), py::arg("stop") = nullptr,
      "The same problem solved by an OMPL planner (path length only): 'rrtstar' (the yardstick and the paper's naive "
      "planner), 'bitstar', or 'rrtconnect' (a first solution, then OMPL's path simplification for the rest of the budget).");

}
