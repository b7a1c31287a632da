#pragma once
// NLopt back-end ("nlopt"): three formulations of the one SphereProblem, chosen by the backend
// option "algorithm" (see nlopt_backend.cpp for the maths, the options and the size limits):
//  - "barrier-lbfgs" (default): L-BFGS on free 3-vectors normalised onto the sphere inside the
//    objective, orientation by a continued log barrier with a continuation on mu ("barrier").
//  - "auglag-lbfgs": AUGLAG around LD_LBFGS on the exact constrained problem ("exact"; dense
//    constraint gradients, refused above 256 MiB of them, about |V| > 2300).
//  - "slsqp": LD_SLSQP on the exact constrained problem ("exact"; dense, refused above 200 vertices).
#include <memory>

#include "solver.hpp"

namespace sm {

BackendInfo nlopt_backend_info();
std::unique_ptr<Backend> make_nlopt_backend();

}  // namespace sm
