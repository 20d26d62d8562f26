// Proc 4's passes for one set of engines (EngineSet): pressure_gradient.cu instantiates the
// four-lane list engine's, other_engines.cu the rest.
#pragma once

#include "stages.hpp"

namespace mps::cuda {

// The term, or the same first taking the collided velocities (ThenCollided, a list engine's
// stage); kListOnly: a term only the list engine runs (its kernels alone instantiated).
template <EngineSet kSet, bool kListOnly = false, class Term>
void launch_gradient_pass(const Term& term, const StageArgs& a, bool then_collided) {
  if (then_collided)
    launch_list_engine<kSet>(ThenCollided<Term>{term}, a.g, a.cfg, a.stream,
                             "pressure gradient, the collided velocities taken");
  else if constexpr (kListOnly)
    launch_list_engine<kSet>(term, a.g, a.cfg, a.stream, "pressure gradient");
  else
    launch_engine<kSet>(term, a.g, a.cfg, a.stream, "pressure gradient");
}

template <EngineSet kSet>
void launch_pressure_gradient_in(const StageArgs& a, bool then_collided) {
  with_gradient_term(a.scheme, a.gradient_form, a.gradient_correction, a.p, a.k, [&](auto term) {
    using Term = decltype(term);
    if constexpr (Term::kReadsLeastPressure) {
      if (finds_least_pressure_in_gradient(a.cfg)) {
        using Running = typename running_minimum_of<Term>::type;
        if constexpr (!std::is_void_v<Running>)
          if (a.cfg.least_pressure_running)
            return launch_gradient_pass<kSet, true>(Running{term}, a, then_collided);
        return launch_gradient_pass<kSet>(LeastPressureFirst<Term>{term}, a, then_collided);
      }
    }
    launch_gradient_pass<kSet>(term, a, then_collided);
  });
}

extern template void launch_pressure_gradient_in<EngineSet::kOthers>(const StageArgs&, bool);

}  // namespace mps::cuda
