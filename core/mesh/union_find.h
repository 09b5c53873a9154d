#pragma once
// Disjoint sets over 0..n−1 (path halving): connected pieces of a mesh.

#include <numeric>
#include <vector>

#include "core/mesh/types.h"

namespace facet {

struct UnionFind {
  std::vector<Index> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), Index{0}); }
  Index find(Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(Index a, Index b) { parent[find(a)] = find(b); }
};

}  // namespace facet
