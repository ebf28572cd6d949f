// The only door to MPI (docs/architecture.md): library code receives a Communicator explicitly and never
// names MPI_COMM_WORLD; MpiSession::world() is the one place that does. The verbs here are what the ghost
// plans (partition/domain.hpp), the set-up (partition/decomposition.hpp) and the run loop's gathers need;
// nothing else in the library includes <mpi.h> but parallel HDF5 in io/ and Zoltan in partition/repartition.cpp,
// which take the communicator's handle.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace numfrac {

// A neighbour exchange in flight: the receive buffers are valid after wait(). Moving it keeps the requests.
class PendingExchange {
 public:
  PendingExchange();
  ~PendingExchange();
  PendingExchange(PendingExchange&&) noexcept;
  PendingExchange& operator=(PendingExchange&&) noexcept;
  // Blocks until every message of the exchange has arrived and been sent; returns the seconds spent waiting.
  double wait();
  bool active() const;

 private:
  friend class Communicator;
  struct Requests;
  std::unique_ptr<Requests> requests_;
};

class Communicator;

// An MPI communicator as MPI's Fortran handle, so that this header needs no <mpi.h>: a caller holding a C
// MPI_Comm passes MpiCommHandle{MPI_Comm_c2f(comm)}.
struct MpiCommHandle {
  int fortran = 0;
};

// MPI for as long as it lives: initialises MPI (thread level "funneled": only the main thread calls MPI) if
// nobody has yet, and finalises it on destruction only if it initialised it. main() and the test mains hold
// one, and every Communicator made from it must be destroyed first.
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  // A communicator over every process of the job (MPI_COMM_WORLD, duplicated).
  Communicator world() const;

 private:
  bool owns_mpi_ = false;
};

class Communicator {
 public:
  // numfrac's own duplicate of `parent` (MPI_Comm_dup, collective over parent's processes), so that its
  // messages never match the caller's; freed on destruction. Any communicator works: the world, or a part of
  // it (MPI_Comm_split) for one run of an ensemble in one job.
  explicit Communicator(MpiCommHandle parent);
  ~Communicator();
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;
  // Moving hands the duplicate over. A Domain keeps a pointer to its Communicator: move one only before
  // anything uses it.
  Communicator(Communicator&&) noexcept;
  Communicator& operator=(Communicator&&) noexcept;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }

  double sum(double local) const;
  std::int64_t sum(std::int64_t local) const;
  // Element-wise sum over ranks, in place (the same length on every rank).
  void sum(std::vector<double>& values) const;
  double max(double local) const;
  // The sum of `local` over the ranks below this one (0 on rank 0); element-wise for a vector.
  std::int64_t exclusive_prefix_sum(std::int64_t local) const;
  std::vector<std::int64_t> exclusive_prefix_sum(const std::vector<std::int64_t>& local) const;
  void sum(std::vector<std::int64_t>& values) const;
  // The largest value over ranks and the lowest rank holding it.
  std::pair<double, int> max_and_rank(double local) const;
  void barrier() const;
  // Ends every rank of this communicator (with Open MPI: of the job) with this exit code (after the caller
  // printed its message).
  [[noreturn]] void abort(int code) const;
  // This communicator (numfrac's duplicate) as MPI's Fortran handle (MPI_Comm_c2f), for libraries that take
  // one (parallel HDF5 in io/), so that their headers need no <mpi.h>.
  int fortran_handle() const;

  // Root's values on every rank (the other ranks' vectors are resized to root's).
  void broadcast(std::vector<int>& values, int root = 0) const;
  void broadcast(std::vector<double>& values, int root = 0) const;
  void broadcast(std::string& text, int root) const;
  // Every rank's `local` (all of one length), concatenated in rank order.
  std::vector<double> allgather(const std::vector<double>& local) const;
  // Every rank's vector concatenated in rank order on root; empty elsewhere.
  std::vector<double> gather_to_root(const std::vector<double>& local) const;
  std::vector<std::int64_t> gather_to_root(const std::vector<std::int64_t>& local) const;
  // send[r]: what this rank sends to rank r (any length; size() entries). Returns what each rank sent here.
  std::vector<std::vector<double>> all_to_all(const std::vector<std::vector<double>>& send) const;
  // A fold in rank order: rank 0 applies step to `carried`, each later rank to the previous rank's result (sent
  // to it); every rank returns the last rank's. A sum over items held in rank order then has the bits of one
  // loop over all of them (O(ranks) latency: for set-up, not for steps).
  std::vector<double> chain(std::vector<double> carried, const std::function<void(std::vector<double>&)>& step) const;
  // Posts the receives (recv[k] from neighbours[k], already sized) and sends (send[k] to neighbours[k]); the
  // buffers must outlive the returned exchange's wait().
  PendingExchange start_exchange(const std::vector<int>& neighbours, const std::vector<std::vector<double>>& send,
                                 std::vector<std::vector<double>>& recv, int tag) const;

 private:
  struct Handle;  // the MPI_Comm
  std::unique_ptr<Handle> handle_;
  int rank_ = 0;
  int size_ = 1;
};

}  // namespace numfrac
