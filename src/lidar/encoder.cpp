// PointPillars encoder (see encoder.h): read the sizes from the config,
// declare the layers under OpenPCDet's names, then the forward as a list of
// steps: pillar features -> scatter -> backbone levels -> concatenation.
#include "lidar/encoder.h"

#include <torch/torch.h>

#include "core/error.h"

namespace sensvla::lidar {
namespace {

namespace nn = torch::nn;

// OpenPCDet's BatchNorm settings for every layer of the encoder.
constexpr double kBnEps = 1e-3;
constexpr double kBnMomentum = 0.01;

nn::Sequential backbone_block(int64_t in, int64_t out, int64_t stride, int64_t extra_layers) {
  nn::Sequential block;
  block->push_back(nn::ZeroPad2d(nn::ZeroPad2dOptions(1)));
  block->push_back(nn::Conv2d(nn::Conv2dOptions(in, out, 3).stride(stride).bias(false)));
  block->push_back(nn::BatchNorm2d(nn::BatchNorm2dOptions(out).eps(kBnEps).momentum(kBnMomentum)));
  block->push_back(nn::ReLU());
  for (int64_t l = 0; l < extra_layers; ++l) {
    block->push_back(nn::Conv2d(nn::Conv2dOptions(out, out, 3).padding(1).bias(false)));
    block->push_back(nn::BatchNorm2d(nn::BatchNorm2dOptions(out).eps(kBnEps).momentum(kBnMomentum)));
    block->push_back(nn::ReLU());
  }
  return block;
}

nn::Sequential deblock(int64_t in, int64_t out, int64_t upsample) {
  nn::Sequential block;
  block->push_back(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(in, out, upsample).stride(upsample).bias(false)));
  block->push_back(nn::BatchNorm2d(nn::BatchNorm2dOptions(out).eps(kBnEps).momentum(kBnMomentum)));
  block->push_back(nn::ReLU());
  return block;
}

}  // namespace

BevShape bev_shape(const LidarConfig& c) {
  c.validate();
  BevShape s;
  int64_t stride = 1;
  for (size_t i = 0; i < c.layer_strides.size(); ++i) {
    stride *= c.layer_strides[i];
    if (stride % c.upsample_strides[i] != 0 || (s.stride != 0 && stride / c.upsample_strides[i] != s.stride)) {
      throw_bad_input("lidar.upsample_strides: level " + std::to_string(i) + " (stride " + std::to_string(stride) +
                      ", upsample " + std::to_string(c.upsample_strides[i]) +
                      ") does not meet the other levels at one whole-cell resolution");
    }
    s.stride = stride / c.upsample_strides[i];
    s.channels += c.upsample_filters[i];
  }
  if (c.grid_y() % stride != 0 || c.grid_x() % stride != 0) {
    throw_bad_input("lidar.pillar_size: a " + std::to_string(c.grid_x()) + " x " + std::to_string(c.grid_y()) +
                    " grid is not a multiple of the backbone's total stride " + std::to_string(stride));
  }
  s.height = c.grid_y() / s.stride;
  s.width = c.grid_x() / s.stride;
  return s;
}

PfnLayerImpl::PfnLayerImpl(int64_t in_features, int64_t channels) {
  linear = register_module("linear", nn::Linear(nn::LinearOptions(in_features, channels).bias(false)));
  norm = register_module("norm", nn::BatchNorm1d(nn::BatchNorm1dOptions(channels).eps(kBnEps).momentum(kBnMomentum)));
}

torch::Tensor PfnLayerImpl::forward(const torch::Tensor& features, const torch::Tensor& num_points) {
  TORCH_CHECK(features.dim() == 3 && num_points.dim() == 1 && num_points.size(0) == features.size(0),
              "PFN: features [P, M, F] and num_points [P] expected, got ", features.sizes(), " and ",
              num_points.sizes());
  const int64_t p = features.size(0), m = features.size(1);
  auto real = torch::arange(m, num_points.options()).unsqueeze(0) < num_points.unsqueeze(1);  // [P, M]
  auto rows = real.view({-1}).nonzero().squeeze(1);                                         // [R]
  auto x = features.reshape({p * m, features.size(2)}).index_select(0, rows);                // [R, F]
  x = torch::relu(norm(linear(x)));                                                          // [R, C]
  auto pillar = torch::div(rows, m, "floor").unsqueeze(1).expand_as(x);
  // Every pillar has a real point, so excluding the initial zeros gives the
  // exact max over real points.
  return torch::zeros({p, x.size(1)}, x.options()).scatter_reduce(0, pillar, x, "amax", /*include_self=*/false);
}

PillarVfeImpl::PillarVfeImpl(int64_t in_features, int64_t channels) {
  pfn_layers = register_module("pfn_layers", nn::ModuleList());
  pfn_layers->push_back(PfnLayer(in_features, channels));
}

torch::Tensor PillarVfeImpl::forward(const torch::Tensor& features, const torch::Tensor& num_points) {
  return pfn_layers->at<PfnLayerImpl>(0).forward(features, num_points);
}

Backbone2dImpl::Backbone2dImpl(const LidarConfig& c) {
  blocks = register_module("blocks", nn::ModuleList());
  deblocks = register_module("deblocks", nn::ModuleList());
  int64_t in = c.pfn_channels;
  for (size_t i = 0; i < c.layer_nums.size(); ++i) {
    blocks->push_back(backbone_block(in, c.num_filters[i], c.layer_strides[i], c.layer_nums[i]));
    deblocks->push_back(deblock(c.num_filters[i], c.upsample_filters[i], c.upsample_strides[i]));
    in = c.num_filters[i];
  }
}

std::vector<torch::Tensor> Backbone2dImpl::levels(const torch::Tensor& canvas) {
  std::vector<torch::Tensor> out;
  auto x = canvas;
  for (size_t i = 0; i < blocks->size(); ++i) {
    x = blocks->at<nn::SequentialImpl>(i).forward(x);
    out.push_back(deblocks->at<nn::SequentialImpl>(i).forward(x));
  }
  return out;
}

torch::Tensor Backbone2dImpl::forward(const torch::Tensor& canvas) { return torch::cat(levels(canvas), 1); }

PointPillarsEncoderImpl::PointPillarsEncoderImpl(const LidarConfig& config)
    : config_(config), shape_(bev_shape(config)) {
  vfe = register_module("vfe", PillarVfe(kPillarFeatures, config.pfn_channels));
  backbone_2d = register_module("backbone_2d", Backbone2d(config));
}

torch::Tensor PointPillarsEncoderImpl::scatter(const torch::Tensor& features, const torch::Tensor& coords,
                                               int64_t batch_size) const {
  const int64_t nx = config_.grid_x(), ny = config_.grid_y();
  TORCH_CHECK(features.dim() == 2 && coords.dim() == 2 && coords.size(1) == 3 && coords.size(0) == features.size(0),
              "scatter: features [P, C] and coords [P, 3] expected, got ", features.sizes(), " and ", coords.sizes());
  auto cell = (coords.select(1, 0) * ny + coords.select(1, 1)) * nx + coords.select(1, 2);  // [P]
  auto canvas = torch::zeros({batch_size * ny * nx, features.size(1)}, features.options());
  canvas = canvas.index_put({cell}, features);
  return canvas.view({batch_size, ny, nx, features.size(1)}).permute({0, 3, 1, 2}).contiguous();
}

torch::Tensor PointPillarsEncoderImpl::forward(const Pillars& pillars) {
  TORCH_CHECK(pillars.features.dim() == 3 && pillars.features.size(2) == kPillarFeatures &&
                  pillars.features.size(1) == config_.max_points_per_pillar,
              "encoder: pillars [P, ", config_.max_points_per_pillar, ", 11] expected, got ",
              pillars.features.sizes());
  auto features = vfe->forward(pillars.features, pillars.num_points);        // [P, C]
  auto canvas = scatter(features, pillars.coords, pillars.batch_size);      // [b, C, ny, nx]
  return backbone_2d->forward(canvas);                                      // [b, C_B, H, W]
}

void PointPillarsEncoderImpl::freeze() {
  frozen_ = true;
  for (auto& p : parameters()) p.set_requires_grad(false);
  train(false);
}

void PointPillarsEncoderImpl::train(bool on) { nn::Module::train(frozen_ ? false : on); }

}  // namespace sensvla::lidar
