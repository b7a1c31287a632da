// Ipopt adapter of SphereProblem. The TNLP below only forwards to the problem's evaluations;
// none of the maths is re-derived here.
//
// End state: an interior-point iterate meets det >= eps only to constr_viol_tol. The default
// tolerances put constr_viol_tol far below eps (both in the problem's scaled units, where the
// mean face has det 1), so that "converged" implies det > 0; the final point is normalised
// (which does not change any det's sign) and certified; every point Ipopt evaluates is offered
// to a ValidIterateTracker, so if the final point is not valid the best valid one is returned,
// and the stats say which (EndState).
#include "ipopt_backend.hpp"

#include "backend_options.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <IpoptConfig.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace sm {
namespace {

using Ipopt::Index;
using Ipopt::Number;
using Clock = std::chrono::steady_clock;

// Checks one caller option against Ipopt's registry before Ipopt reads it, so that a refusal names
// the option and what it takes (Ipopt's stream reader only fails, and with print_level 0 silently).
void check_ipopt_option(Ipopt::RegisteredOptions& registry, const std::string& key, const std::string& value) {
  Ipopt::SmartPtr<const Ipopt::RegisteredOption> opt = registry.GetOption(key);
  if (Ipopt::IsNull(opt)) throw std::invalid_argument("ipopt: unknown option '" + key + "'");
  const std::string given = "ipopt: option " + key + "=" + value;
  if (value.empty() || value.find_first_of(" \t\r\n\"") != std::string::npos)  // Ipopt reads options as tokens
    throw std::invalid_argument(given + ": an empty value or one with spaces or quotes cannot be passed to Ipopt");
  auto bound = [](bool has, bool strict, double v, bool lower) {
    if (!has) return std::string(lower ? "(-inf" : "inf)");
    const std::string n = BackendOptionReader::format(v);
    return lower ? (strict ? "(" : "[") + n : n + (strict ? ")" : "]");
  };
  switch (opt->Type()) {
    case Ipopt::OT_Number: {
      double d = 0;
      if (!parse_decimal(value, &d) || !opt->IsValidNumberSetting(d))
        throw std::invalid_argument(given + " is not a number in " +
                                    // (Ipopt leaves the strictness of a missing bound uninitialized: not read then)
                                    bound(opt->HasLower(), opt->HasLower() && opt->LowerStrict(),
                                          opt->HasLower() ? opt->LowerNumber() : 0, true) +
                                    ", " +
                                    bound(opt->HasUpper(), opt->HasUpper() && opt->UpperStrict(),
                                          opt->HasUpper() ? opt->UpperNumber() : 0, false));
      break;
    }
    case Ipopt::OT_Integer: {
      errno = 0;
      char* end = nullptr;
      const long v = std::strtol(value.c_str(), &end, 10);
      const bool integer = std::isdigit(static_cast<unsigned char>(value.back())) && *end == '\0' && errno == 0 &&
                           !std::isspace(static_cast<unsigned char>(value[0])) && v >= std::numeric_limits<Index>::min() &&
                           v <= std::numeric_limits<Index>::max();
      if (!integer || !opt->IsValidIntegerSetting(static_cast<Index>(v)))
        throw std::invalid_argument(given + " is not an integer in " +
                                    bound(opt->HasLower(), false, opt->HasLower() ? opt->LowerInteger() : 0, true) + ", " +
                                    bound(opt->HasUpper(), false, opt->HasUpper() ? opt->UpperInteger() : 0, false));
      break;
    }
    case Ipopt::OT_String:
      if (!opt->IsValidStringSetting(value)) {
        std::string list;
        for (const auto& e : opt->GetValidStrings()) list += (list.empty() ? "" : ", ") + e.value_;
        throw std::invalid_argument(given + ": the value must be one of " + list);
      }
      break;
    default: throw std::invalid_argument("ipopt: option '" + key + "' has an unknown type");
  }
}

const char* native_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "Unknown";
}

class SphereTNLP : public Ipopt::TNLP {
 public:
  SphereTNLP(const SphereProblem& p, const Points& start, const SolverOptions& o, SolverSummary& s)
      : p_(p), start_(start), opt_(o), sum_(s), tracker_(p), t0_(Clock::now()) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h, IndexStyleEnum& style) override {
    n = p_.num_variables();
    m = p_.num_constraints();
    nnz_jac = p_.jacobian_nnz();
    nnz_h = p_.hessian_nnz();
    style = TNLP::C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index, Number* gl, Number* gu) override {
    for (Index i = 0; i < n; ++i) xl[i] = -2e19, xu[i] = 2e19;
    p_.constraint_bounds(gl, gu, 2e19);
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index, bool init_lambda,
                          Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    std::copy(start_.data(), start_.data() + n, x);
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& f) override {
    ++sum_.objective_evaluations;
    f = p_.objective(x);
    return std::isfinite(f);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    p_.objective_gradient(x, g);
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    ++sum_.constraint_evaluations;
    p_.constraints(x, g);
    tracker_.offer(x);
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* rows, Index* cols, Number* values) override {
    if (!values) {
      p_.jacobian_structure(rows, cols);
    } else {
      ++sum_.jacobian_evaluations;
      p_.jacobian_values(x, values);
    }
    return true;
  }
  bool eval_h(Index, const Number* x, bool, Number sigma, Index, const Number* lambda, bool, Index, Index* rows,
              Index* cols, Number* values) override {
    if (!values) {
      p_.hessian_structure(rows, cols);
    } else {
      ++sum_.hessian_evaluations;
      p_.hessian_values(x, sigma, lambda, values);
    }
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number obj, Number inf_pr, Number, Number mu, Number,
                             Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    IterationRecord r;
    r.iteration = iter;
    r.objective = obj;
    r.constraint_violation = inf_pr;
    r.mu = mu;
    r.time_s = std::chrono::duration<double>(Clock::now() - t0_).count();
    if (opt_.keep_trace) sum_.trace.push_back(r);
    if (opt_.progress && opt_.progress(r) == ProgressAction::Stop) {
      caller_stop_ = true;
      return false;  // Ipopt ends with User_Requested_Stop
    }
    if (opt_.time_limit_s > 0 && r.time_s > opt_.time_limit_s) {
      time_limit_hit_ = true;
      return false;
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number* g, const Number*, Number obj, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    final_x_.assign(x, x + n);
    sum_.solver_objective = obj;
    // max-norm violation of the constraints as stated (scaled units)
    double viol = 0;
    const int nv = p_.num_vertices();
    for (int i = 0; i < nv; ++i) viol = std::max(viol, std::abs(g[i] - 1.0));
    const int no = nv + p_.num_orientation_constraints();
    for (int r = nv; r < no; ++r) viol = std::max(viol, p_.eps_fraction() - g[r]);
    if (p_.has_edge_constraints()) {  // distance outside each edge row's band
      std::vector<double> lo(p_.num_constraints()), hi(p_.num_constraints());
      p_.constraint_bounds(lo.data(), hi.data(), 2e19);
      for (int r = no; r < p_.num_constraints(); ++r) viol = std::max({viol, lo[r] - g[r], g[r] - hi[r]});
    }
    sum_.final_constraint_violation = viol;
  }

  const std::vector<double>& final_x() const { return final_x_; }
  const ValidIterateTracker& tracker() const { return tracker_; }
  bool time_limit_hit() const { return time_limit_hit_; }
  bool caller_stop() const { return caller_stop_; }

 private:
  const SphereProblem& p_;
  const Points& start_;
  const SolverOptions& opt_;
  SolverSummary& sum_;
  ValidIterateTracker tracker_;
  Clock::time_point t0_;
  std::vector<double> final_x_;
  bool time_limit_hit_ = false, caller_stop_ = false;
};

// Ipopt's refusal of the caller's options, checked against its registry and its own reader
// (without a problem): "" when accepted.
std::string refusal_of_options(Ipopt::IpoptApplication& app, const SolverOptions& options) {
  return refusal_of([&] {
    refuse_repeated_options("ipopt", options.backend_options);
    std::ostringstream text;
    for (const auto& kv : options.backend_options) {
      check_ipopt_option(*app.RegOptions(), kv.first, kv.second);
      text << kv.first << " " << kv.second << "\n";
    }
    text << "print_level 0\nsb yes\n";
    std::istringstream in(text.str());
    if (app.Initialize(in) != Ipopt::Solve_Succeeded) {
      std::string keys;
      for (const auto& kv : options.backend_options) keys += " " + kv.first + "=" + kv.second;
      throw std::invalid_argument("ipopt: invalid option among:" + keys);
    }
  });
}

class IpoptBackend : public Backend {
 public:
  BackendInfo info() const override { return ipopt_backend_info(); }
  std::string validate(const SolverOptions& options) const override {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    return refusal_of_options(*app, options);
  }

  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    SolverSummary sum;
    sum.backend = "ipopt";
    const auto t0 = Clock::now();
    sum.initial_objective = problem.objective(start.data());

    // Defaults (each overridable by the caller's backend_options).
    const double eps = problem.eps_fraction();
    std::vector<std::pair<std::string, std::string>> defaults = {
        {"linear_solver", "mumps"},
        {"hessian_approximation", "exact"},
        {"tol", fmt(options.tolerance)},
        {"max_iter", std::to_string(options.max_iterations)},
        // Far below eps (scaled units): "converged" then means every det > 0.
        {"constr_viol_tol", fmt(eps > 0 ? 1e-2 * eps : 1e-8)},
        {"acceptable_constr_viol_tol", fmt(eps > 0 ? 1e-1 * eps : 1e-7)},
        {"mu_strategy", "monotone"},  // fewer iterations than adaptive on most meshes measured
        {"print_level", "0"},
        {"sb", "yes"},
    };
    std::ostringstream opt_text;
    std::set<std::string> user_keys;
    for (const auto& kv : options.backend_options) user_keys.insert(kv.first);
    for (const auto& kv : defaults)
      if (!user_keys.count(kv.first)) opt_text << kv.first << " " << kv.second << "\n";
    for (const auto& kv : options.backend_options) opt_text << kv.first << " " << kv.second << "\n";

    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    if (const std::string why = refusal_of_options(*app, options); !why.empty()) throw std::invalid_argument(why);
    std::istringstream in(opt_text.str());
    Ipopt::ApplicationReturnStatus st = app->Initialize(in);
    if (st != Ipopt::Solve_Succeeded) {
      std::string keys;
      for (const auto& kv : options.backend_options) keys += " " + kv.first + "=" + kv.second;
      throw std::invalid_argument("ipopt: invalid option among:" + keys);
    }
    for (const auto& kv : defaults)
      if (!user_keys.count(kv.first)) sum.options_used.push_back(kv);
    for (const auto& kv : options.backend_options) sum.options_used.push_back(kv);

    Ipopt::SmartPtr<SphereTNLP> nlp = new SphereTNLP(problem, start, options, sum);
    st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(nlp)));
    sum.native_status = native_name(st);
    sum.iterations = Ipopt::IsValid(app->Statistics()) ? app->Statistics()->IterationCount()
                                                    : static_cast<int>(sum.trace.size());

    switch (st) {
      case Ipopt::Solve_Succeeded: sum.status = SolveStatus::Converged; break;
      case Ipopt::Solved_To_Acceptable_Level: sum.status = SolveStatus::Acceptable; break;
      case Ipopt::Maximum_Iterations_Exceeded: sum.status = SolveStatus::IterationLimit; break;
      case Ipopt::Maximum_CpuTime_Exceeded: sum.status = SolveStatus::TimeLimit; break;
      case Ipopt::User_Requested_Stop:
        sum.status = nlp->caller_stop()      ? SolveStatus::Stopped
                     : nlp->time_limit_hit() ? SolveStatus::TimeLimit
                                             : SolveStatus::Failed;
        break;
      case Ipopt::Infeasible_Problem_Detected: sum.status = SolveStatus::Infeasible; break;
      case Ipopt::Invalid_Option: {  // a combination Ipopt refuses only when it starts
        std::string keys;
        for (const auto& kv : options.backend_options) keys += " " + kv.first + "=" + kv.second;
        throw std::invalid_argument("ipopt: Ipopt refused the options (Invalid_Option) among:" + keys);
      }
      default: sum.status = SolveStatus::Failed; break;
    }
    sum.message = std::string("Ipopt returned ") + sum.native_status;
    if (sum.status == SolveStatus::Stopped) sum.message += " (stopped by the caller)";
    // The limit in effect: a caller's max_iter / max_cpu_time replaces SolverOptions' own.
    auto given = [&](const char* key) -> const std::string* {
      for (const auto& kv : options.backend_options)
        if (kv.first == key) return &kv.second;
      return nullptr;
    };
    if (sum.status == SolveStatus::IterationLimit) {
      sum.limit = SolveLimit::Iterations;
      const std::string* v = given("max_iter");
      sum.limit_option = v ? "max_iter" : "";
      sum.limit_value = v ? std::strtod(v->c_str(), nullptr) : options.max_iterations;
    } else if (sum.status == SolveStatus::TimeLimit) {
      sum.limit = SolveLimit::Time;
      const std::string* v = st == Ipopt::Maximum_CpuTime_Exceeded ? given("max_cpu_time") : nullptr;
      sum.limit_option = v ? "max_cpu_time" : "";
      sum.limit_value = v ? std::strtod(v->c_str(), nullptr) : options.time_limit_s;
    }
    const auto& fx = nlp->final_x();
    finalize_end_state(problem, start, fx.empty() ? nullptr : fx.data(), &nlp->tracker(), options, sum);
    if (sum.end_state != EndState::FinalIterate)
      sum.message += std::string("; its final point is not a valid map, returned: ") + to_string(sum.end_state);
    sum.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return sum;
  }

 private:
  static std::string fmt(double v) {
    std::ostringstream s;
    s.precision(6);
    s << v;
    return s.str();
  }
};

}  // namespace

BackendInfo ipopt_backend_info() {
  BackendInfo i{"ipopt", "Ipopt interior point (MUMPS), exact Hessian; the paper's solver", true, true, true, false,
                true, true};
  i.version = IPOPT_VERSION;
  i.distortion_objective = true;
  return i;
}

std::unique_ptr<Backend> make_ipopt_backend() { return std::make_unique<IpoptBackend>(); }

}  // namespace sm
