// Distributed repartitioning of a running body (docs/parallel.md, "Repartitioning"): every rank describes only
// its owned particles and their live bonds, and Zoltan (graph partitioning in its REPARTITION approach, which
// weighs the cut against the particles moved, or geometric recursive bisection) computes the new owner of each
// in parallel; or PT-Scotch partitions the distributed graph. No rank holds more than its own part of the
// graph, and the header needs no <mpi.h>.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "partition/communicator.hpp"

namespace numfrac {

// This rank's part of the graph: its owned vertices and, per vertex, its edges (CSR over `edge_offset`).
struct LocalGraph {
  int dimension = 3;
  std::vector<std::int64_t> gid;         // per owned vertex, its global id (< 2^32)
  std::vector<double> xyz;               // per owned vertex, 3 coordinates (m)
  std::vector<float> weight;             // per owned vertex, its modelled cost (> 0)
  std::vector<std::size_t> edge_offset;  // vertices + 1 entries
  std::vector<std::int64_t> edge_gid;    // the other end's global id
  std::vector<int> edge_rank;            // the other end's owner now
  // Parts: 0 = one per rank, the vertices' current part their rank. Otherwise that many parts, and `part`
  // holds each vertex's current part (`numfrac partition` cuts for R ranks in one process this way).
  int parts = 0;
  std::vector<int> part;
};

enum class RepartitionMethod { graph, rcb, scotch };

// The modelled cost of an owned particle, in units of one particle's integration: its own integration, its
// live bonds (each evaluated and summed at both ends), the contact pairs it is an end of, and the ghost copies
// of it this rank sends every step (docs/parallel.md, "Cost model": the fit that gives these).
struct CostModel {
  double particle = 1.0;
  double bond = 1.0;
  double contact = 1.0;
  double ghost = 1.0;
  double of(double bonds, double contacts, double ghosts) const {
    return particle + bond * bonds + contact * contacts + ghost * ghosts;
  }
};

struct RepartitionOptions {
  RepartitionMethod method = RepartitionMethod::graph;
  double imbalance_tolerance = 1.03;  // max/mean part weight the partitioner aims below
  // Graph method: the cost of moving a vertex against that of cutting an edge, for one step of the interval
  // the partition is for (Zoltan's PHG_REPART_MULTIPLIER: the interval's steps).
  double migration_multiplier = 100.0;
};

struct RepartitionOutcome {
  std::vector<int> destination;                          // per owned vertex, its new rank
  double seconds = 0.0;                                  // the partitioner's wall time (slowest rank)
  std::int64_t moved = 0;                                // vertices whose rank changes (whole graph)
  std::int64_t cut = 0;                                  // edges between two ranks afterwards (each counted once)
  double imbalance_before = 1.0, imbalance_after = 1.0;  // max/mean rank weight
};

// Collective. The graph's edges must be symmetric (each edge listed by both ends' ranks).
RepartitionOutcome repartition_graph(const LocalGraph& graph, const Communicator& comm,
                                     const RepartitionOptions& options = {});

// PT-Scotch's partition of the distributed graph into `parts` (SCOTCH_dgraphPart, balanced within
// `tolerance`), relabelled so that each new part keeps the label of the current part it shares the most weight
// with: per owned vertex, its part (partition/scotch_repartition.cpp). Collective.
std::vector<int> scotch_parts(const LocalGraph& graph, const Communicator& comm, int parts, double tolerance,
                              const std::vector<int>& current);

// max/mean over ranks of `local` (collective); 1 when the mean is 0.
double imbalance_of(double local, const Communicator& comm);

}  // namespace numfrac
