// Halo<D>: what the step needs from the other ranks, as a few verbs whose serial form is a no-op. On one rank
// it holds no Domain: the ghost update does nothing, a reduction returns its argument, and a bond's index in
// the whole body is its local index. The parts of the step talk to other ranks only through it.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "model/periodic.hpp"
#include "partition/domain.hpp"
#include "partition/reproducible_sum.hpp"

namespace numfrac {

template <int D>
class Halo {
 public:
  Halo() = default;
  explicit Halo(std::unique_ptr<Domain<D>> domain) : domain_(std::move(domain)) {}

  bool distributed() const { return domain_ != nullptr; }
  const Domain<D>* domain() const { return domain_.get(); }
  Domain<D>* domain() { return domain_.get(); }
  int rank() const { return domain_ ? domain_->rank() : 0; }

  // Periodic images (model/periodic.hpp), placed from their origins after every ghost update: the body's cell
  // and image list (they stay where the body holds them).
  void set_images(const PeriodicCell& cell, const std::vector<PeriodicImage>& images) {
    cell_ = &cell;
    images_ = images.empty() ? nullptr : &images;
  }

  // Ghost update: the owners post the state of every ghost; finish waits for and unpacks it (seconds waited).
  // Periodic images follow: at once on one rank, after the ghosts (their origins may be ghosts) on several.
  void start_update(Particles<D>& p) {
    if (domain_) domain_->start_update(p);
    if (!images_) return;
    if (domain_) images_stale_ = true;
    else refresh_images(p, *cell_, *images_);
  }
  bool update_pending() const { return (domain_ && domain_->update_pending()) || images_stale_; }
  double finish_update(Particles<D>& p) {
    const double waited = domain_ ? domain_->finish_update(p) : 0.0;
    if (images_stale_) {
      refresh_images(p, *cell_, *images_);
      images_stale_ = false;
    }
    return waited;
  }

  // values[a] for the owned particles a -> for every local particle, ghosts from their owners.
  std::vector<double> share_with_ghosts(const Particles<D>& p, std::vector<double> values) {
    if (!domain_) return values;
    return domain_->share_with_ghosts(p, std::move(values));
  }

  // Reductions over ranks (the identity on one rank).
  double sum(double x) const { return domain_ ? domain_->comm().sum(x) : x; }
  std::int64_t sum(std::int64_t x) const { return domain_ ? domain_->comm().sum(x) : x; }
  void sum(std::vector<double>& values) const {
    if (domain_) domain_->comm().sum(values);
  }
  // A sum whose bits do not depend on how the terms are spread over ranks and threads, nor on their order
  // (partition/reproducible_sum.hpp).
  double reproducible_sum(const std::vector<double>& terms) const {
    return ::numfrac::reproducible_sum(terms, domain_ ? &domain_->comm() : nullptr);
  }
  // Several such sums in one batch (sums[q] the sum of terms[q], the same bits as one by one), with two
  // collectives in all; every rank passes the same number of quantities.
  void reproducible_sums(const std::vector<std::vector<double>>& terms, std::vector<double>& sums) const {
    ::numfrac::reproducible_sums(terms, domain_ ? &domain_->comm() : nullptr, sums);
  }
  double max(double x) const { return domain_ ? domain_->comm().max(x) : x; }
  bool any(bool x) const { return domain_ ? domain_->comm().max(x ? 1.0 : 0.0) > 0.0 : x; }
  // The largest value and the rank holding it; NaN counts as the largest (sent as +infinity for MAXLOC).
  std::pair<double, int> max_and_rank(double x) const {
    if (!domain_) return {x, 0};
    return domain_->comm().max_and_rank(std::isnan(x) ? HUGE_VAL : x);
  }
  void broadcast(std::string& text, int root) const {
    if (domain_) domain_->comm().broadcast(text, root);
  }

  int ranks() const { return domain_ ? domain_->comm().size() : 1; }
  // send[r]: what this rank sends to rank r (ranks() vectors); returns what each rank sent here, in rank order
  // (on one rank: send itself).
  std::vector<std::vector<double>> all_to_all(const std::vector<std::vector<double>>& send) const {
    return domain_ ? domain_->comm().all_to_all(send) : send;
  }

  // Bond k's index in the whole body's bond order.
  std::int64_t global_bond(std::size_t k) const {
    return domain_ ? domain_->global_bond[k] : static_cast<std::int64_t>(k);
  }

 private:
  std::unique_ptr<Domain<D>> domain_;  // null on one rank
  const PeriodicCell* cell_ = nullptr;
  const std::vector<PeriodicImage>* images_ = nullptr;  // null without images
  bool images_stale_ = false;
};

}  // namespace numfrac
