// A model with nothing but its FAP list and a feature count: enough for what reads only
// those (the personal model's applier and its key), in the tests and the fuzz target.
#pragma once

#include <initializer_list>

#include "eri/model.hpp"

namespace eriface {

inline EriModel modelOfFaps(std::initializer_list<int> faps, int features) {
  EriModel m;
  m.basis.count = features;
  SvrGroup g;
  for (int fap : faps) {
    SvrFap f;
    f.fap = fap;
    g.faps.push_back(f);
  }
  m.groups.push_back(g);
  return m;
}

}  // namespace eriface
