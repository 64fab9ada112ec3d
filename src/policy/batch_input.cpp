// data::Batch -> policy::ModelInput (see batch_input.h).
#include "policy/batch_input.h"

#include <torch/torch.h>

#include "core/error.h"
#include "text/prompt.h"
#include "vlm/image_preprocess.h"

namespace sensvla::policy {

ModelInput model_input(const data::Batch& batch, const text::Tokenizer& tokenizer, PolicyModelImpl& model) {
  if (!batch.normalized) throw_internal("model_input: the batch must be normalised");
  const torch::Device device = model.device();
  const auto& vc = model.vlm->config;
  const int64_t b = batch.size();
  ModelInput in;
  std::vector<torch::Tensor> pixel_parts;
  const bool have_images = batch.images.defined() && batch.images.dim() == 5 && batch.images.size(2) > 0;
  for (int64_t i = 0; i < b; ++i) {
    std::optional<text::ViewGrid> front, rear;
    if (have_images && batch.cameras_present[i].item<bool>()) {
      std::vector<torch::Tensor> views = {batch.images[i][0], batch.images[i][1]};
      auto pre = vlm::preprocess_views(views, vc.image, model.config.vlm.image_max_pixels);
      pixel_parts.push_back(pre.pixel_values);
      front = text::ViewGrid{pre.grids[0][0], pre.grids[0][1], pre.grids[0][2]};
      rear = text::ViewGrid{pre.grids[1][0], pre.grids[1][1], pre.grids[1][2]};
      in.vlm.grids.insert(in.vlm.grids.end(), pre.grids.begin(), pre.grids.end());
    }
    auto prompt = text::build_vla_prompt(tokenizer, batch.prompts[static_cast<size_t>(i)], front, rear,
                                         {vc.vision.spatial_merge_size});
    in.vlm.ids.emplace_back(prompt.ids.begin(), prompt.ids.end());
  }
  if (!pixel_parts.empty()) in.vlm.pixel_values = torch::cat(pixel_parts).to(device);
  in.vlm.state = batch.state.to(device);
  in.history = batch.history.to(device);
  in.history_keep = batch.history_keep.to(device);
  in.history_present = batch.history_present.to(device);
  if (model.kind == ModelKind::SensVLA) {
    in.points = batch.points.to(device);
    in.point_batch = batch.point_batch.to(device);
  }
  return in;
}

}  // namespace sensvla::policy
