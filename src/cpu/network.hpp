// The UNet of the CPU engine (facts 1.2-1.4): the blocks of net::architecture(weights.config), each
// wired as its BlockSpec says; parameters are read from a net::Weights by their state_dict names. Eval-mode
// forward with planned memory (infer, src/cpu/inference.cpp), train-mode forward (batch statistics, keeps
// every activation the backward needs) and backward to parameter gradients.
#pragma once

#include <string>
#include <vector>

#include "dlsd/cpu/backend.hpp"
#include "dlsd/cpu/host_arena.hpp"
#include "dlsd/cpu/kernels.hpp"
#include "dlsd/net/architecture.hpp"

namespace dlsd::cpu {

// conv3x3 -> ReLU -> BatchNorm, with the buffers of one forward.
struct ConvBn {
  int w = -1, b = -1, gamma = -1, beta = -1, rmean = -1, rvar = -1;  // tensor indices
  int cin = 0, cout = 0;
  Shape out_shape;
  std::vector<float> act;  // relu(conv(x)) (pre-BN)
  std::vector<float> out;  // BN output
  std::vector<float> mean, var, invstd;
};

// One block of net::architecture(): two ConvBn, and for a head its 1x1 conv.
struct Block {
  ConvBn a, b;
  int w1 = -1, b1 = -1;   // head: the 1x1 conv (".6")
  std::vector<float> in;  // train-mode input when it is computed (pooled or concatenated)
  Shape in_shape;         // its shape (or that of the tensor read as it is)
  std::vector<float> z;   // head: 1x1 output before the final activation [N, 1, H, W]
  std::vector<float> d;   // backward: gradient of the output (b.out)
  bool has_d = false;     // backward: d holds a contribution
};

class UNet {
 public:
  // Binds to `w` (kept by reference: the owner keeps it alive and may update values in place).
  UNet(net::Weights& w, const CpuOptions& options);

  // Train-mode forward of x [N, 1, H, W] (batch statistics). Fills df_norm (= relu(z_df)) and
  // line_level (= pi * sigmoid(z_af)), each [N, H, W], and updates the running statistics
  // (momentum 0.1, unbiased variance, facts 1.5).
  void forward_train(const float* x, int n, int h, int w, std::vector<float>& df_norm,
                     std::vector<float>& line_level);
  // After a train-mode forward: gradients of a scalar loss given d loss / d df_norm and
  // d loss / d line_level [N, H, W]. grads is parallel to weights.tensors (overwritten).
  void backward(const std::vector<float>& g_df_norm, const std::vector<float>& g_line_level,
                std::vector<std::vector<float>>& grads);

  // Eval-mode forward of one image, or of the tile `where` of a larger one, with every activation
  // in one arena planned by tensor lifetime (dlsd/memory_plan.hpp) and kept across calls, so a
  // batch touches fresh memory only when a larger input arrives. x is [h, w]; writes
  // df_norm and line_level [h * w].
  void infer(const float* x, int h, int w, const net::TileGeometry& where, float* df_norm, float* line_level);
  // Bytes infer() holds for an h x w input: the arena plus the convolution workspaces.
  uint64_t infer_bytes(int h, int w) const;

  const net::Weights& weights() const { return w_; }
  // Wall time of each block in the last forward (BlockSpec names; pooling and upsampling are
  // counted in the block that reads them).
  const std::vector<net::LayerTime>& timings() const { return timings_; }
  // Releases the activation buffers (they are reallocated by the next forward).
  void release();
  // To be called after the weights were changed in place: infer() keeps the convolutions'
  // rearranged weights (Workspace::prepared) from one call to the next.
  void weights_changed();

 private:
  void convbn_forward(ConvBn& L, const float* x, Shape xs);
  // Returns the block output (B.b.out).
  const float* block_forward(Block& B, const float* x, Shape xs);
  void convbn_backward(ConvBn& L, const float* x, Shape xs, const float* dout, float* dx,
                       std::vector<std::vector<float>>& g);
  void block_backward(Block& B, const float* x, Shape xs, const float* dout, float* dx,
                      std::vector<std::vector<float>>& g);
  // The tensor block i reads in train mode (the input copy, an earlier output or B.in).
  const float* block_input(std::size_t i) const;
  // Backward of block i's input op into the output gradients of the blocks it read.
  void input_backward(std::size_t i, const float* dx);
  // The gradient buffer of block `from`'s output, zeroed when nothing has been added yet.
  float* grad_of(int from);
  const float* p(int idx) const { return w_.tensors[std::size_t(idx)].data.data(); }
  float* pm(int idx) { return w_.tensors[std::size_t(idx)].data.data(); }

  struct InferProgram;
  InferProgram infer_program(int h, int w) const;
  // One eval-mode conv + ReLU + BN of infer(); origin: the tensor's (0, 0) in the whole image.
  void infer_conv(const ConvBn& L, const float* x, Shape xs, float* y, int origin_x, int origin_y);
  // A head over bands of rows of the backbone output `feat` (scratch: the band buffers).
  // keep (x1 > 0): only the kept rows and columns of the output are needed.
  void head_bands(const Block& hd, const float* feat, Shape fs, float* scratch,
                  const net::TileGeometry& where, const Workspace::Window& keep, float* out, bool df);

  net::Weights& w_;
  bool last_train_ = false;
  HostArena arena_;  // infer()'s activations
  std::vector<net::LayerTime> timings_;
  int threads_ = 1;
  float momentum_ = 0.1f, eps_ = 1e-5f;
  std::vector<net::BlockSpec> arch_;  // net::architecture(w.config)
  std::vector<Block> blocks_;         // parallel to arch_
  std::vector<float> x_;              // train-mode input copy
  Shape x_shape_;
  Workspace ws_;
  std::vector<float> scratch_dz_, scratch_mid_;
  // Backward scratch: the gradient of a block's input and of a head's 1x1 input.
  std::vector<float> d_in_, head_grad_;
};

}  // namespace dlsd::cpu
