// PT-Scotch as a distributed repartitioner (docs/parallel.md, "Repartitioning"). Debian 12's PT-Scotch (7.0.3)
// has no SCOTCH_dgraphRepart, so the parts come from SCOTCH_dgraphPart, which partitions the distributed graph
// afresh, and are then relabelled so that each new part takes the label of the old part it shares the most
// weight with: the migration is what the relabelling leaves, not a term the partitioner weighs.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <mpi.h>
// ptscotch.h needs <stdio.h> and <stdint.h> first (it declares FILE * functions).
#include <scotch/ptscotch.h>
#include <stdint.h>
#include <cstdio>

#include "partition/repartition.hpp"

namespace numfrac {
namespace {

void scotch_check(int status, const char* what) {
  if (status != 0) throw std::runtime_error(std::string("PT-Scotch: ") + what + " failed");
}

}  // namespace

std::vector<int> scotch_parts(const LocalGraph& graph, const Communicator& comm, int parts, double tolerance,
                              const std::vector<int>& current) {
  const std::size_t n = graph.gid.size();
  const auto ranks = static_cast<std::size_t>(comm.size());
  // Scotch numbers the vertices globally, rank by rank: rank r's owned vertices follow those of ranks < r.
  const std::vector<double> counts = comm.allgather(std::vector<double>{double(n)});
  double first = 0.0;
  for (int r = 0; r < comm.rank(); ++r) first += counts[static_cast<std::size_t>(r)];
  double total_vertices = 0.0;
  for (const double c : counts) total_vertices += c;
  if (total_vertices > double(SCOTCH_NUMMAX) / 2)
    throw std::logic_error("scotch_parts: more vertices than PT-Scotch's 32-bit numbers hold");
  std::vector<std::pair<std::int64_t, SCOTCH_Num>> mine(n);
  for (std::size_t v = 0; v < n; ++v) mine[v] = {graph.gid[v], static_cast<SCOTCH_Num>(first + double(v))};
  std::sort(mine.begin(), mine.end());
  auto number_of = [&](std::int64_t gid) {
    const auto at = std::lower_bound(mine.begin(), mine.end(), std::make_pair(gid, SCOTCH_Num{-1}));
    if (at == mine.end() || at->first != gid)
      throw std::logic_error("scotch_parts: an edge's end is not owned by the rank it names");
    return at->second;
  };
  // The other ends' numbers, asked of their owners (in edge order per owner).
  std::vector<std::vector<double>> ask(ranks);
  for (std::size_t e = 0; e < graph.edge_gid.size(); ++e)
    if (graph.edge_rank[e] != comm.rank())
      ask[static_cast<std::size_t>(graph.edge_rank[e])].push_back(double(graph.edge_gid[e]));
  const std::vector<std::vector<double>> asked = comm.all_to_all(ask);
  std::vector<std::vector<double>> answer(ranks);
  for (std::size_t r = 0; r < ranks; ++r)
    for (const double g : asked[r]) answer[r].push_back(double(number_of(static_cast<std::int64_t>(g))));
  const std::vector<std::vector<double>> answers = comm.all_to_all(answer);
  std::vector<std::size_t> next(ranks, 0);
  // CSR without loops; a pair joined by several bonds is one edge weighted by their count (Scotch wants a
  // simple graph), the same on both ends' ranks, so the graph stays symmetric.
  std::vector<SCOTCH_Num> vertex_start(1, 0), edges, edge_weights;
  std::vector<SCOTCH_Num> around;
  for (std::size_t v = 0; v < n; ++v) {
    around.clear();
    for (std::size_t e = graph.edge_offset[v]; e < graph.edge_offset[v + 1]; ++e) {
      SCOTCH_Num other = 0;
      if (graph.edge_rank[e] == comm.rank()) {
        other = number_of(graph.edge_gid[e]);
      } else {
        const auto r = static_cast<std::size_t>(graph.edge_rank[e]);
        other = static_cast<SCOTCH_Num>(answers[r][next[r]++]);
      }
      if (other != static_cast<SCOTCH_Num>(first + double(v))) around.push_back(other);
    }
    std::sort(around.begin(), around.end());
    for (std::size_t k = 0; k < around.size();) {
      std::size_t m = k;
      while (m < around.size() && around[m] == around[k]) ++m;
      edges.push_back(around[k]);
      edge_weights.push_back(static_cast<SCOTCH_Num>(m - k));
      k = m;
    }
    vertex_start.push_back(static_cast<SCOTCH_Num>(edges.size()));
  }
  // Integer vertex weights: the modelled costs scaled so that their sum stays well inside 32 bits.
  double local_weight = 0.0;
  for (const float w : graph.weight) local_weight += double(w);
  const double total_weight = comm.sum(local_weight);
  const double scale = total_weight > 0.0 ? std::min(1000.0, 1.0e9 / total_weight) : 1.0;
  std::vector<SCOTCH_Num> vertex_weights(n);
  for (std::size_t v = 0; v < n; ++v)
    vertex_weights[v] = std::max<SCOTCH_Num>(1, static_cast<SCOTCH_Num>(std::lround(double(graph.weight[v]) * scale)));

  MPI_Comm mpi = MPI_Comm_f2c(comm.fortran_handle());
  SCOTCH_Dgraph dgraph;
  scotch_check(SCOTCH_dgraphInit(&dgraph, mpi), "SCOTCH_dgraphInit");
  std::vector<SCOTCH_Num> new_part(std::max<std::size_t>(n, 1), 0);
  int status =
      SCOTCH_dgraphBuild(&dgraph, 0, static_cast<SCOTCH_Num>(n), static_cast<SCOTCH_Num>(n), vertex_start.data(),
                         nullptr, vertex_weights.data(), nullptr, static_cast<SCOTCH_Num>(edges.size()),
                         static_cast<SCOTCH_Num>(edges.size()), edges.data(), nullptr, edge_weights.data());
  SCOTCH_Strat strategy;
  if (status == 0) {
    SCOTCH_stratInit(&strategy);
    status = SCOTCH_stratDgraphMapBuild(&strategy, SCOTCH_STRATDEFAULT, comm.size(), parts, tolerance - 1.0);
    SCOTCH_randomReset();  // the same parts every time for the same graph and rank count
    if (status == 0) status = SCOTCH_dgraphPart(&dgraph, parts, &strategy, new_part.data());
    SCOTCH_stratExit(&strategy);
  }
  SCOTCH_dgraphExit(&dgraph);
  scotch_check(status, "SCOTCH_dgraphPart");

  // Relabel: the weight each (new part, old part) pair shares, summed on rank 0, matched greedily by weight.
  std::map<std::pair<int, int>, double> shared;
  for (std::size_t v = 0; v < n; ++v) shared[{static_cast<int>(new_part[v]), current[v]}] += double(graph.weight[v]);
  std::vector<double> triples;
  for (const auto& [key, w] : shared) {
    triples.push_back(double(key.first));
    triples.push_back(double(key.second));
    triples.push_back(w);
  }
  const std::vector<double> all = comm.gather_to_root(triples);
  std::vector<int> label(static_cast<std::size_t>(parts), -1);
  if (comm.is_root()) {
    std::map<std::pair<int, int>, double> summed;
    for (std::size_t k = 0; k + 2 < all.size(); k += 3)
      summed[{static_cast<int>(all[k]), static_cast<int>(all[k + 1])}] += all[k + 2];
    std::vector<std::pair<double, std::pair<int, int>>> order;
    for (const auto& [key, w] : summed) order.push_back({-w, key});
    std::sort(order.begin(), order.end());
    std::vector<bool> taken(static_cast<std::size_t>(parts), false);
    for (const auto& [w, key] : order) {
      const auto p = static_cast<std::size_t>(key.first), q = static_cast<std::size_t>(key.second);
      if (label[p] < 0 && !taken[q]) {
        label[p] = key.second;
        taken[q] = true;
      }
    }
    std::size_t free_label = 0;
    for (int& l : label)
      if (l < 0) {
        while (taken[free_label]) ++free_label;
        l = static_cast<int>(free_label);
        taken[free_label] = true;
      }
  }
  comm.broadcast(label);
  std::vector<int> destination(n);
  for (std::size_t v = 0; v < n; ++v) destination[v] = label[static_cast<std::size_t>(new_part[v])];
  return destination;
}

}  // namespace numfrac
