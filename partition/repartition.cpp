#include "partition/repartition.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <stdexcept>
#include <string>

#include <mpi.h>
#include <zoltan.h>

namespace numfrac {
namespace {

struct Callbacks {
  const LocalGraph* graph;
};

int count_objects(void* data, int* ierr) {
  *ierr = ZOLTAN_OK;
  return static_cast<int>(static_cast<Callbacks*>(data)->graph->gid.size());
}

void list_objects(void* data, int, int, ZOLTAN_ID_PTR gids, ZOLTAN_ID_PTR lids, int wdim, float* weights, int* ierr) {
  const LocalGraph& g = *static_cast<Callbacks*>(data)->graph;
  for (std::size_t v = 0; v < g.gid.size(); ++v) {
    gids[v] = static_cast<ZOLTAN_ID_TYPE>(g.gid[v]);
    lids[v] = static_cast<ZOLTAN_ID_TYPE>(v);
    if (wdim > 0) weights[v] = g.weight[v];
  }
  *ierr = ZOLTAN_OK;
}

int geometry_dimension(void* data, int* ierr) {
  *ierr = ZOLTAN_OK;
  return static_cast<Callbacks*>(data)->graph->dimension;
}

void geometry(void* data, int, int, int n, ZOLTAN_ID_PTR, ZOLTAN_ID_PTR lids, int dims, double* out, int* ierr) {
  const LocalGraph& g = *static_cast<Callbacks*>(data)->graph;
  for (int q = 0; q < n; ++q)
    for (int c = 0; c < dims; ++c) out[q * dims + c] = g.xyz[3 * lids[q] + static_cast<std::size_t>(c)];
  *ierr = ZOLTAN_OK;
}

void count_edges(void* data, int, int, int n, ZOLTAN_ID_PTR, ZOLTAN_ID_PTR lids, int* edges, int* ierr) {
  const LocalGraph& g = *static_cast<Callbacks*>(data)->graph;
  for (int q = 0; q < n; ++q) edges[q] = static_cast<int>(g.edge_offset[lids[q] + 1] - g.edge_offset[lids[q]]);
  *ierr = ZOLTAN_OK;
}

void list_edges(void* data, int, int, int n, ZOLTAN_ID_PTR, ZOLTAN_ID_PTR lids, int*, ZOLTAN_ID_PTR nbor,
                int* nbor_rank, int wdim, float* ewgt, int* ierr) {
  const LocalGraph& g = *static_cast<Callbacks*>(data)->graph;
  std::size_t at = 0;
  for (int q = 0; q < n; ++q)
    for (std::size_t e = g.edge_offset[lids[q]]; e < g.edge_offset[lids[q] + 1]; ++e, ++at) {
      nbor[at] = static_cast<ZOLTAN_ID_TYPE>(g.edge_gid[e]);
      nbor_rank[at] = g.edge_rank[e];
      if (wdim > 0) ewgt[at] = 1.0f;
    }
  *ierr = ZOLTAN_OK;
}

void current_parts(void* data, int, int, int n, ZOLTAN_ID_PTR, ZOLTAN_ID_PTR lids, int* parts, int* ierr) {
  const LocalGraph& g = *static_cast<Callbacks*>(data)->graph;
  for (int q = 0; q < n; ++q) parts[q] = g.part[lids[q]];
  *ierr = ZOLTAN_OK;
}

void check(int status, const char* what) {
  if (status != ZOLTAN_OK && status != ZOLTAN_WARN)
    throw std::runtime_error(std::string("Zoltan: ") + what + " failed (status " + std::to_string(status) + ")");
}

}  // namespace

double imbalance_of(double local, const Communicator& comm) {
  const double mean = comm.sum(local) / comm.size();
  return mean > 0.0 ? comm.max(local) / mean : 1.0;
}

RepartitionOutcome repartition_graph(const LocalGraph& graph, const Communicator& comm,
                                     const RepartitionOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = graph.gid.size();
  for (const std::int64_t g : graph.gid)
    if (g < 0 || g > static_cast<std::int64_t>(std::numeric_limits<ZOLTAN_ID_TYPE>::max()))
      throw std::logic_error("repartition_graph: a global id beyond Zoltan's id type");
  const int parts = graph.parts > 0 ? graph.parts : comm.size();
  const bool own_parts = graph.parts > 0;
  if (own_parts && graph.part.size() != n) throw std::logic_error("repartition_graph: one current part per vertex");
  RepartitionOutcome out;
  if (own_parts) {
    out.destination = graph.part;
  } else {
    out.destination.assign(n, comm.rank());
  }
  auto part_imbalance = [&](const std::vector<int>& part) {
    std::vector<double> weight(static_cast<std::size_t>(parts), 0.0);
    for (std::size_t v = 0; v < n; ++v) weight[static_cast<std::size_t>(part[v])] += graph.weight[v];
    comm.sum(weight);
    double total = 0.0, largest = 0.0;
    for (const double w : weight) {
      total += w;
      largest = std::max(largest, w);
    }
    return total > 0.0 ? largest * parts / total : 1.0;
  };
  out.imbalance_before = part_imbalance(out.destination);
  const std::vector<int> before = out.destination;
  if (parts > 1 && options.method == RepartitionMethod::scotch) {
    out.destination = scotch_parts(graph, comm, parts, options.imbalance_tolerance, before);
  } else if (parts > 1) {
    static bool initialised = false;
    if (!initialised) {
      float version = 0.0f;
      check(Zoltan_Initialize(0, nullptr, &version), "Zoltan_Initialize");
      initialised = true;
    }
    MPI_Comm mpi = MPI_Comm_f2c(comm.fortran_handle());
    Zoltan_Struct* zz = Zoltan_Create(mpi);
    if (!zz) throw std::runtime_error("Zoltan_Create failed");
    Callbacks data{&graph};
    Zoltan_Set_Param(zz, "DEBUG_LEVEL", "0");
    Zoltan_Set_Param(zz, "NUM_GID_ENTRIES", "1");
    Zoltan_Set_Param(zz, "NUM_LID_ENTRIES", "1");
    Zoltan_Set_Param(zz, "OBJ_WEIGHT_DIM", "1");
    Zoltan_Set_Param(zz, "RETURN_LISTS", "EXPORT");
    Zoltan_Set_Param(zz, "NUM_GLOBAL_PARTS", std::to_string(parts).c_str());
    if (own_parts) Zoltan_Set_Part_Multi_Fn(zz, current_parts, &data);
    Zoltan_Set_Param(zz, "IMBALANCE_TOL", std::to_string(options.imbalance_tolerance).c_str());
    Zoltan_Set_Num_Obj_Fn(zz, count_objects, &data);
    Zoltan_Set_Obj_List_Fn(zz, list_objects, &data);
    if (options.method == RepartitionMethod::graph) {
      Zoltan_Set_Param(zz, "LB_METHOD", "GRAPH");
      Zoltan_Set_Param(zz, "GRAPH_PACKAGE", "PHG");
      Zoltan_Set_Param(zz, "LB_APPROACH", "REPARTITION");
      Zoltan_Set_Param(zz, "EDGE_WEIGHT_DIM", "1");
      Zoltan_Set_Param(zz, "CHECK_GRAPH", "0");
      Zoltan_Set_Param(zz, "PHG_REPART_MULTIPLIER", std::to_string(options.migration_multiplier).c_str());
      Zoltan_Set_Num_Edges_Multi_Fn(zz, count_edges, &data);
      Zoltan_Set_Edge_List_Multi_Fn(zz, list_edges, &data);
    } else {
      Zoltan_Set_Param(zz, "LB_METHOD", "RCB");
      Zoltan_Set_Param(zz, "KEEP_CUTS", "0");
      Zoltan_Set_Num_Geom_Fn(zz, geometry_dimension, &data);
      Zoltan_Set_Geom_Multi_Fn(zz, geometry, &data);
    }
    int changes = 0, gid_entries = 0, lid_entries = 0, n_import = 0, n_export = 0;
    ZOLTAN_ID_PTR import_gids = nullptr, import_lids = nullptr, export_gids = nullptr, export_lids = nullptr;
    int *import_procs = nullptr, *import_parts = nullptr, *export_procs = nullptr, *export_parts = nullptr;
    const int status = Zoltan_LB_Partition(zz, &changes, &gid_entries, &lid_entries, &n_import, &import_gids,
                                           &import_lids, &import_procs, &import_parts, &n_export, &export_gids,
                                           &export_lids, &export_procs, &export_parts);
    if (status == ZOLTAN_OK || status == ZOLTAN_WARN)
      for (int q = 0; q < n_export; ++q) out.destination[export_lids[q]] = export_parts[q];
    Zoltan_LB_Free_Part(&import_gids, &import_lids, &import_procs, &import_parts);
    Zoltan_LB_Free_Part(&export_gids, &export_lids, &export_procs, &export_parts);
    Zoltan_Destroy(&zz);
    check(status, "Zoltan_LB_Partition");
  }
  out.seconds = comm.max(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // The outcome: moved vertices, the new rank weights, and the cut (the other ends' new ranks asked of their
  // owners now: each rank answers for the gids it owns).
  std::int64_t moved = 0;
  for (std::size_t v = 0; v < n; ++v) moved += out.destination[v] != before[v];
  out.imbalance_after = part_imbalance(out.destination);
  out.moved = comm.sum(moved);
  std::vector<std::vector<double>> ask(static_cast<std::size_t>(comm.size()));
  for (std::size_t e = 0; e < graph.edge_gid.size(); ++e)
    if (graph.edge_rank[e] != comm.rank())
      ask[static_cast<std::size_t>(graph.edge_rank[e])].push_back(double(graph.edge_gid[e]));
  const std::vector<std::vector<double>> asked = comm.all_to_all(ask);
  std::vector<std::pair<std::int64_t, int>> mine(n);
  for (std::size_t v = 0; v < n; ++v) mine[v] = {graph.gid[v], out.destination[v]};
  std::sort(mine.begin(), mine.end());
  std::vector<std::vector<double>> answer(asked.size());
  for (std::size_t r = 0; r < asked.size(); ++r)
    for (const double g : asked[r]) {
      const auto at = std::lower_bound(mine.begin(), mine.end(), std::make_pair(static_cast<std::int64_t>(g), -1));
      if (at == mine.end() || at->first != static_cast<std::int64_t>(g))
        throw std::logic_error("repartition_graph: an edge's end is not owned by the rank it names");
      answer[r].push_back(double(at->second));
    }
  const std::vector<std::vector<double>> answers = comm.all_to_all(answer);
  std::vector<std::size_t> next(answers.size(), 0);
  std::int64_t cut_ends = 0;
  for (std::size_t v = 0; v < n; ++v)
    for (std::size_t e = graph.edge_offset[v]; e < graph.edge_offset[v + 1]; ++e) {
      int other = 0;
      if (graph.edge_rank[e] == comm.rank()) {
        const auto at = std::lower_bound(mine.begin(), mine.end(), std::make_pair(graph.edge_gid[e], -1));
        other = at->second;
      } else {
        const auto r = static_cast<std::size_t>(graph.edge_rank[e]);
        other = static_cast<int>(answers[r][next[r]++]);
      }
      cut_ends += other != out.destination[v];
    }
  out.cut = comm.sum(cut_ends) / 2;
  return out;
}

}  // namespace numfrac
