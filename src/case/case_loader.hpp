// Internal entry point of the case loader, for tests that must bound the work a
// (possibly mutated) case may ask for.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "mps/case.hpp"

namespace mps {

// parse_case with an extra ceiling on the particle count: a case needing more than
// max_particles throws CaseError (key 'particles.spacing') before generating anything.
Case parse_case_limited(const std::string& text, const std::string& path,
                        const std::vector<std::string>& overrides, std::size_t max_particles,
                        Particles particles = Particles::kGenerate);
// The same with the whole budget (load_case's).
Case parse_case_budgeted(const std::string& text, const std::string& path,
                         const std::vector<std::string>& overrides, const ParticleBudget& budget,
                         Particles particles);

}  // namespace mps
