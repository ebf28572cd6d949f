// The only door to MPI (ARCHITECTURE.md section 1): library code receives a Communicator explicitly and
// never names MPI_COMM_WORLD. This runs use one rank; the halo/migration plans of the MPI issue
// are built on these verbs.
#pragma once

#include <cstdint>
#include <string>

namespace numfrac {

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
  double max(double local) const;
  void barrier() const;
  // Ends every rank of the job with this exit code (after the caller printed its message).
  [[noreturn]] void abort(int code) const;

 private:
  int rank_ = 0;
  int size_ = 1;
  bool owns_mpi_ = false;
};

}  // namespace numfrac
