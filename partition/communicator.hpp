// The only door to MPI (ARCHITECTURE.md section 1): library code receives a Communicator explicitly and
// never names MPI_COMM_WORLD. The verbs here are what the halo plans (partition/halo.hpp), the set-up
// (partition/decomposition.hpp) and the run loop's gathers need; nothing else includes <mpi.h>.
#pragma once

#include <cstdint>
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

class Communicator {
 public:
  // Initialises MPI (thread level "funneled": only the main thread calls MPI) if nobody has yet; finalises it
  // on destruction only if this object initialised it.
  Communicator(int* argc, char*** argv);
  ~Communicator();
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;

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
  // Ends every rank of the job with this exit code (after the caller printed its message).
  [[noreturn]] void abort(int code) const;
  // The communicator as MPI's Fortran handle (MPI_Comm_c2f), for libraries that take one (parallel HDF5 in
  // io/), so that their headers need no <mpi.h>.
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
  // Posts the receives (recv[k] from neighbours[k], already sized) and sends (send[k] to neighbours[k]); the
  // buffers must outlive the returned exchange's wait().
  PendingExchange start_exchange(const std::vector<int>& neighbours, const std::vector<std::vector<double>>& send,
                                 std::vector<std::vector<double>>& recv, int tag) const;

 private:
  int rank_ = 0;
  int size_ = 1;
  bool owns_mpi_ = false;
};

}  // namespace numfrac
