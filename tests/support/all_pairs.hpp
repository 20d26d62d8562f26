// A pair term's own sum over every pair, without buckets: the brute-force reference the
// CPU tests compare the engines and the physics against.
#pragma once

namespace mps::testing {

// Every particle the term applies to, summed over all n particles.
template <class Term>
void all_pairs(const Term& term, int n) {
  for (int i = 0; i < n; ++i) {
    if (!term.applies(i)) continue;
    const auto self = term.self(i);
    typename Term::Acc acc{};
    for (int j = 0; j < n; ++j) term.add(acc, self, term.other(j));
    term.finish(i, self, acc);
  }
}

}  // namespace mps::testing
