// The synchronous default of Backend's asynchronous interface (dlsd/net/model.hpp): a backend
// that computes on the host runs the forward when it is submitted.
#include "dlsd/error.hpp"
#include "dlsd/net/model.hpp"

namespace dlsd::net {

void Backend::submit_tile(ImageView<const float> input01, const TileGeometry& where) {
  ForwardResult r;
  const int64_t t0 = steady_now_ns();
  r.fields = forward_tile(input01, where);
  r.timeline.push_back({"unet", t0, steady_now_ns()});
  r.stages = last_stages();
  done_.push_back(std::move(r));
}

ForwardResult Backend::collect() {
  if (done_.empty()) fail(ErrorKind::Internal, "Backend::collect: no forward was submitted");
  ForwardResult r = std::move(done_.front());
  done_.pop_front();
  return r;
}

}  // namespace dlsd::net
