#include "partition/communicator.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <stdexcept>

#include <mpi.h>

namespace numfrac {

struct PendingExchange::Requests {
  std::vector<MPI_Request> requests;
};

PendingExchange::PendingExchange() = default;
PendingExchange::~PendingExchange() {
  if (active()) wait();
}
PendingExchange::PendingExchange(PendingExchange&&) noexcept = default;
PendingExchange& PendingExchange::operator=(PendingExchange&& other) noexcept {
  if (this != &other) {
    if (active()) wait();
    requests_ = std::move(other.requests_);
  }
  return *this;
}
bool PendingExchange::active() const { return requests_ && !requests_->requests.empty(); }

double PendingExchange::wait() {
  if (!active()) return 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  MPI_Waitall(static_cast<int>(requests_->requests.size()), requests_->requests.data(), MPI_STATUSES_IGNORE);
  requests_->requests.clear();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

MpiSession::MpiSession(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    int provided = 0;
    MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    owns_mpi_ = true;
  }
}

MpiSession::~MpiSession() {
  int finalised = 0;
  MPI_Finalized(&finalised);
  if (owns_mpi_ && !finalised) MPI_Finalize();
}

Communicator MpiSession::world() const { return Communicator(MpiCommHandle{MPI_Comm_c2f(MPI_COMM_WORLD)}); }

struct Communicator::Handle {
  MPI_Comm comm = MPI_COMM_NULL;
};

Communicator::Communicator(MpiCommHandle parent) : handle_(std::make_unique<Handle>()) {
  MPI_Comm_dup(MPI_Comm_f2c(parent.fortran), &handle_->comm);
  MPI_Comm_rank(handle_->comm, &rank_);
  MPI_Comm_size(handle_->comm, &size_);
}

Communicator::~Communicator() {
  int finalised = 0;
  MPI_Finalized(&finalised);
  // After MPI_Finalize every communicator is gone already.
  if (handle_ && handle_->comm != MPI_COMM_NULL && !finalised) MPI_Comm_free(&handle_->comm);
}

Communicator::Communicator(Communicator&&) noexcept = default;
Communicator& Communicator::operator=(Communicator&& other) noexcept {
  if (this != &other) {
    Communicator gone(std::move(*this));  // frees this object's duplicate
    handle_ = std::move(other.handle_);
    rank_ = other.rank_;
    size_ = other.size_;
  }
  return *this;
}

double Communicator::sum(double local) const {
  double total = 0.0;
  MPI_Allreduce(&local, &total, 1, MPI_DOUBLE, MPI_SUM, handle_->comm);
  return total;
}

std::int64_t Communicator::sum(std::int64_t local) const {
  std::int64_t total = 0;
  MPI_Allreduce(&local, &total, 1, MPI_INT64_T, MPI_SUM, handle_->comm);
  return total;
}

void Communicator::sum(std::vector<double>& values) const {
  if (size_ == 1 || values.empty()) return;
  MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM, handle_->comm);
}

double Communicator::max(double local) const {
  double m = 0.0;
  MPI_Allreduce(&local, &m, 1, MPI_DOUBLE, MPI_MAX, handle_->comm);
  return m;
}

std::pair<double, int> Communicator::max_and_rank(double local) const {
  struct {
    double value;
    int rank;
  } in{local, rank_}, out{};
  MPI_Allreduce(&in, &out, 1, MPI_DOUBLE_INT, MPI_MAXLOC, handle_->comm);
  return {out.value, out.rank};
}

void Communicator::barrier() const { MPI_Barrier(handle_->comm); }

std::int64_t Communicator::exclusive_prefix_sum(std::int64_t local) const {
  std::int64_t below = 0;
  MPI_Exscan(&local, &below, 1, MPI_INT64_T, MPI_SUM, handle_->comm);
  return rank_ == 0 ? 0 : below;
}

std::vector<std::int64_t> Communicator::exclusive_prefix_sum(const std::vector<std::int64_t>& local) const {
  std::vector<std::int64_t> below(local.size(), 0);
  if (size_ > 1 && !local.empty())
    MPI_Exscan(local.data(), below.data(), static_cast<int>(local.size()), MPI_INT64_T, MPI_SUM, handle_->comm);
  if (rank_ == 0) std::fill(below.begin(), below.end(), 0);
  return below;
}

void Communicator::sum(std::vector<std::int64_t>& values) const {
  if (size_ == 1 || values.empty()) return;
  MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_INT64_T, MPI_SUM, handle_->comm);
}

int Communicator::fortran_handle() const { return static_cast<int>(MPI_Comm_c2f(handle_->comm)); }

void Communicator::abort(int code) const {
  if (size_ > 1) MPI_Abort(handle_->comm, code);
  std::exit(code);
}

void Communicator::broadcast(std::vector<int>& values, int root) const {
  if (size_ == 1) return;
  long long n = static_cast<long long>(values.size());
  MPI_Bcast(&n, 1, MPI_LONG_LONG, root, handle_->comm);
  values.resize(static_cast<std::size_t>(n));
  MPI_Bcast(values.data(), static_cast<int>(n), MPI_INT, root, handle_->comm);
}

void Communicator::broadcast(std::vector<double>& values, int root) const {
  if (size_ == 1) return;
  long long n = static_cast<long long>(values.size());
  MPI_Bcast(&n, 1, MPI_LONG_LONG, root, handle_->comm);
  values.resize(static_cast<std::size_t>(n));
  MPI_Bcast(values.data(), static_cast<int>(n), MPI_DOUBLE, root, handle_->comm);
}

void Communicator::broadcast(std::string& text, int root) const {
  if (size_ == 1) return;
  long long n = static_cast<long long>(text.size());
  MPI_Bcast(&n, 1, MPI_LONG_LONG, root, handle_->comm);
  text.resize(static_cast<std::size_t>(n));
  MPI_Bcast(text.data(), static_cast<int>(n), MPI_CHAR, root, handle_->comm);
}

std::vector<double> Communicator::chain(std::vector<double> carried,
                                        const std::function<void(std::vector<double>&)>& step) const {
  constexpr int kChainTag = 7301;
  const int n = static_cast<int>(carried.size());
  if (rank_ > 0) MPI_Recv(carried.data(), n, MPI_DOUBLE, rank_ - 1, kChainTag, handle_->comm, MPI_STATUS_IGNORE);
  step(carried);
  if (rank_ + 1 < size_) MPI_Send(carried.data(), n, MPI_DOUBLE, rank_ + 1, kChainTag, handle_->comm);
  if (size_ > 1) MPI_Bcast(carried.data(), n, MPI_DOUBLE, size_ - 1, handle_->comm);
  return carried;
}

std::vector<double> Communicator::allgather(const std::vector<double>& local) const {
  std::vector<double> all(local.size() * static_cast<std::size_t>(size_));
  MPI_Allgather(local.data(), static_cast<int>(local.size()), MPI_DOUBLE, all.data(), static_cast<int>(local.size()),
                MPI_DOUBLE, handle_->comm);
  return all;
}

namespace {
template <class T>
std::vector<T> gather_impl(const std::vector<T>& local, MPI_Datatype type, MPI_Comm comm, int rank, int size) {
  const int n = static_cast<int>(local.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), displs(static_cast<std::size_t>(size), 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  std::vector<T> all;
  if (rank == 0) {
    long long total = 0;
    for (int r = 0; r < size; ++r) {
      displs[static_cast<std::size_t>(r)] = static_cast<int>(total);
      total += counts[static_cast<std::size_t>(r)];
    }
    if (total > 2147483647LL) throw std::runtime_error("gather to rank 0: more than 2^31 values");
    all.resize(static_cast<std::size_t>(total));
  }
  MPI_Gatherv(local.data(), n, type, all.data(), counts.data(), displs.data(), type, 0, comm);
  return all;
}
}  // namespace

std::vector<double> Communicator::gather_to_root(const std::vector<double>& local) const {
  if (size_ == 1) return local;
  return gather_impl(local, MPI_DOUBLE, handle_->comm, rank_, size_);
}

std::vector<std::int64_t> Communicator::gather_to_root(const std::vector<std::int64_t>& local) const {
  if (size_ == 1) return local;
  return gather_impl(local, MPI_INT64_T, handle_->comm, rank_, size_);
}

std::vector<std::vector<double>> Communicator::all_to_all(const std::vector<std::vector<double>>& send) const {
  const auto p = static_cast<std::size_t>(size_);
  if (send.size() != p) throw std::logic_error("Communicator::all_to_all: one send vector per rank");
  std::vector<int> send_counts(p), recv_counts(p), send_displs(p, 0), recv_displs(p, 0);
  std::vector<double> send_flat;
  for (std::size_t r = 0; r < p; ++r) {
    send_displs[r] = static_cast<int>(send_flat.size());
    send_counts[r] = static_cast<int>(send[r].size());
    send_flat.insert(send_flat.end(), send[r].begin(), send[r].end());
  }
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, handle_->comm);
  std::size_t total = 0;
  for (std::size_t r = 0; r < p; ++r) {
    recv_displs[r] = static_cast<int>(total);
    total += static_cast<std::size_t>(recv_counts[r]);
  }
  std::vector<double> recv_flat(total);
  MPI_Alltoallv(send_flat.data(), send_counts.data(), send_displs.data(), MPI_DOUBLE, recv_flat.data(),
                recv_counts.data(), recv_displs.data(), MPI_DOUBLE, handle_->comm);
  std::vector<std::vector<double>> recv(p);
  for (std::size_t r = 0; r < p; ++r)
    recv[r].assign(recv_flat.begin() + recv_displs[r], recv_flat.begin() + recv_displs[r] + recv_counts[r]);
  return recv;
}

PendingExchange Communicator::start_exchange(const std::vector<int>& neighbours,
                                             const std::vector<std::vector<double>>& send,
                                             std::vector<std::vector<double>>& recv, int tag) const {
  PendingExchange exchange;
  exchange.requests_ = std::make_unique<PendingExchange::Requests>();
  auto& requests = exchange.requests_->requests;
  requests.reserve(2 * neighbours.size());
  for (std::size_t k = 0; k < neighbours.size(); ++k) {
    if (recv[k].empty()) continue;
    requests.emplace_back();
    MPI_Irecv(recv[k].data(), static_cast<int>(recv[k].size()), MPI_DOUBLE, neighbours[k], tag, handle_->comm,
              &requests.back());
  }
  for (std::size_t k = 0; k < neighbours.size(); ++k) {
    if (send[k].empty()) continue;
    requests.emplace_back();
    MPI_Isend(send[k].data(), static_cast<int>(send[k].size()), MPI_DOUBLE, neighbours[k], tag, handle_->comm,
              &requests.back());
  }
  return exchange;
}

}  // namespace numfrac
