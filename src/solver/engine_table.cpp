#include "solver/engine_table.hpp"

#include <stdexcept>

namespace mps {

const EngineEntry& find_engine(Backend backend, const std::string& name) {
  for (const EngineEntry& e : kEngines)
    if (e.backend == backend && (name.empty() ? e.is_default : name == e.name)) return e;
  throw std::runtime_error("unknown " + std::string(backend == Backend::kCuda ? "CUDA" : "CPU") +
                           " engine '" + name + "' (" + engine_names(backend) + ")");
}

PhysicsParams physics_for(Backend backend, const SolverOptions& options, PhysicsParams physics,
                          long particles) {
  const EngineEntry& e = find_engine(backend, options.engine);
  if (physics.bucket_skin_given) return physics;
  if (e.small_case_skin > 0 && particles < kSmallCaseParticles)
    physics.bucket_skin = e.small_case_skin;
  else if (e.bucket_skin > 0)
    physics.bucket_skin = e.bucket_skin;
  return physics;
}

std::string engine_names(Backend backend) {
  std::string names;
  for (const EngineEntry& e : kEngines) {
    if (e.backend != backend) continue;
    names += (names.empty() ? "" : ", ") + std::string(e.name) + (e.is_default ? " (default)" : "");
  }
  return names;
}

}  // namespace mps
