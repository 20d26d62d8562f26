// Proc 4 + 5: pressure gradient, then the corrected velocity and position.
#include "physics/particle_update.hpp"
#include "stages.hpp"

namespace mps::cuda {

namespace {

// The term, or the same first taking the collided velocities (ThenCollided, a list engine's
// stage); kListOnly: a term only the list engine runs (its kernels alone instantiated).
template <bool kListOnly = false, class Term>
void launch_gradient_pass(const Term& term, const StageArgs& a, bool then_collided) {
  if (then_collided)
    launch_list_engine(ThenCollided<Term>{term}, a.g, a.cfg, a.stream,
                       "pressure gradient, the collided velocities taken");
  else if constexpr (kListOnly)
    launch_list_engine(term, a.g, a.cfg, a.stream, "pressure gradient");
  else
    launch_engine(term, a.g, a.cfg, a.stream, "pressure gradient");
}

}  // namespace

void launch_pressure_gradient(const StageArgs& a, bool then_collided) {
  with_gradient_term(a.scheme, a.gradient_form, a.gradient_correction, a.p, a.k, [&](auto term) {
    using Term = decltype(term);
    if constexpr (Term::kReadsLeastPressure) {
      if (finds_least_pressure_in_gradient(a.cfg)) {
        using Running = typename running_minimum_of<Term>::type;
        if constexpr (!std::is_void_v<Running>)
          if (a.cfg.least_pressure_running)
            return launch_gradient_pass<true>(Running{term}, a, then_collided);
        return launch_gradient_pass(LeastPressureFirst<Term>{term}, a, then_collided);
      }
    }
    launch_gradient_pass(term, a, then_collided);
  });
}

void launch_correct(const StageArgs& a, const double* d_dt, const GridGeometry& grid,
                    const Vec4* d_ref, const StepReductions& reductions) {
  const ParticleView p = a.p;
  launch_update_and_reduce(
      p, [=] __device__(int i) { correct(p, i, real(*d_dt), grid); }, d_ref, reductions, a.stream,
      "correct");
}

}  // namespace mps::cuda
