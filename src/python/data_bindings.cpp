// sensvla.data.Dataset's native half: a map-style view of one split of an
// indexed dataset directory (data/dataset.h). Item i is the split's i-th
// sample in (sequence, t0) order, assembled by data::SampleAssembler, run
// through the transform pipeline (data/transforms.h) and collated by
// data::collate, the loader's own code: the tensors handed to Python are the
// ones collate made, viewed without their batch axis (same storage; the
// last item's data pointers are kept for the tests to compare).
//
// Item keys: images [V, H, W, 3] uint8, cameras_present (), state [20],
// history [L, 20], history_keep [L] bool, history_present (), points
// [N, 5], actions [A, 6] (float32; z-space when normalised), prompt,
// task_group, sequence (str), t0_ns (int).
//
// Randomness: the pipeline has no random step here (no dropout options), so
// an item is a pure function of (dataset, split, i).
//
// cpp_loader_batches runs the C++ data::Loader over the same dataset for the
// tests and the benchmark.
#include <map>
#include <mutex>

#include "core/norm_stats.h"
#include "data/assembler.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "data/transforms.h"
#include "python/bindings.h"

namespace sensvla::python {
namespace {

struct DatasetArgs {
  std::string path, split = "train", stats_path;
  bool normalize = false, with_lidar = true;
  int image_width = 0, image_height = 0;
};

class NativeDataset {
 public:
  explicit NativeDataset(const DatasetArgs& args) : args_(args) {
    data::DatasetOptions options;
    options.dir = args.path;
    options.quiet = true;
    dataset_ = std::make_shared<data::Dataset>(options);
    split_ = data::parse_split(args.split, "split");
    refs_ = dataset_->samples(split_);
    transforms_.image_width = args.image_width;
    transforms_.image_height = args.image_height;
    transforms_.normalize = args.normalize;
    if (args.normalize)
      stats_ = std::make_shared<NormStats>(args.stats_path.empty() ? dataset_->compute_stats()
                                                                     : load_norm_stats(args.stats_path));
    pipeline_ = data::make_pipeline(transforms_, stats_);
  }

  int64_t size() const { return static_cast<int64_t>(refs_.size()); }

  data::Batch batch_of(int64_t i) {
    if (i < 0) i += size();
    if (i < 0 || i >= size())
      throw_bad_input("Dataset index " + std::to_string(i) + ": expected 0 <= index < " + std::to_string(size()));
    std::lock_guard<std::mutex> lock(mutex_);
    const data::SampleRef& ref = refs_[static_cast<size_t>(i)];
    auto& assembler = assemblers_[ref.sequence];
    if (!assembler)
      assembler = std::make_unique<data::SampleAssembler>(dataset_->recording(ref.sequence), dataset_->options().config);
    data::Sample s;
    assembler->assemble(ref.t0, &s, args_.with_lidar);
    data::Rng rng(static_cast<uint64_t>(i));
    data::run_pipeline(pipeline_, s, rng);
    return data::collate({s});
  }

  const data::Dataset& dataset() const { return *dataset_; }
  std::shared_ptr<data::Dataset> shared() const { return dataset_; }
  const DatasetArgs& args() const { return args_; }
  const data::TransformOptions& transforms() const { return transforms_; }
  std::shared_ptr<const NormStats> stats() const { return stats_; }
  data::Split split() const { return split_; }
  std::map<std::string, int64_t> last_data_ptrs;

 private:
  DatasetArgs args_;
  std::shared_ptr<data::Dataset> dataset_;
  data::Split split_ = data::Split::Train;
  std::vector<data::SampleRef> refs_;
  data::TransformOptions transforms_;
  std::shared_ptr<const NormStats> stats_;
  std::vector<data::Transform> pipeline_;
  std::mutex mutex_;
  std::map<int, std::unique_ptr<data::SampleAssembler>> assemblers_;
};

// The tensors of a batch as a dict; `row` >= 0 takes that sample's views.
py::dict batch_dict(const data::Batch& b, int64_t row, std::map<std::string, int64_t>* ptrs) {
  py::dict d;
  auto put = [&](const char* key, const torch::Tensor& t) {
    torch::Tensor v = row >= 0 && key != std::string("points") ? t[row] : t;
    if (ptrs) (*ptrs)[key] = reinterpret_cast<int64_t>(t.data_ptr());
    d[key] = v;
  };
  put("images", b.images);
  put("cameras_present", b.cameras_present);
  put("state", b.state);
  put("history", b.history);
  put("history_keep", b.history_keep);
  put("history_present", b.history_present);
  put("points", b.points);
  put("actions", b.actions);
  if (row >= 0) {
    d["prompt"] = b.prompts[row];
    d["task_group"] = b.task_groups[row];
    d["sequence"] = b.sequences[row];
    d["t0_ns"] = b.t0_ns[row];
  } else {
    d["point_batch"] = b.point_batch;
    d["prompt"] = b.prompts;
    d["task_group"] = b.task_groups;
    d["sequence"] = b.sequences;
    d["t0_ns"] = b.t0_ns;
  }
  return d;
}

py::dict get_item(NativeDataset& ds, int64_t i) {
  data::Batch b;
  {
    py::gil_scoped_release release;
    b = ds.batch_of(i);
  }
  ds.last_data_ptrs.clear();
  return batch_dict(b, 0, &ds.last_data_ptrs);
}

// Every batch (up to max_batches, <= 0: all) of one epoch of the C++ Loader
// over the dataset's split, unshuffled, the last partial batch kept.
py::list cpp_loader_batches(NativeDataset& ds, int batch_size, int workers, int64_t max_batches) {
  data::LoaderOptions o;
  o.split = ds.split();
  o.batch_size = batch_size;
  o.workers = workers;
  o.shuffle = false;
  o.drop_last = false;
  o.with_lidar = ds.args().with_lidar;
  o.transforms = ds.transforms();
  data::Loader loader(ds.dataset(), ds.stats(), o);
  py::list out;
  for (int64_t k = 0; max_batches <= 0 || k < max_batches; ++k) {
    std::optional<data::Batch> b;
    {
      py::gil_scoped_release release;
      b = loader.next();
    }
    if (!b) break;
    out.append(batch_dict(*b, -1, nullptr));
  }
  return out;
}

}  // namespace

void bind_data(py::module_& m) {
  py::class_<NativeDataset>(m, "NativeDataset")
      .def(py::init([](const std::string& path, const std::string& split, bool normalize, bool with_lidar,
                       int image_width, int image_height, const std::string& stats_path) {
             DatasetArgs a{path, split, stats_path, normalize, with_lidar, image_width, image_height};
             py::gil_scoped_release release;
             return std::make_unique<NativeDataset>(a);
           }),
           py::arg("path"), py::arg("split") = "train", py::arg("normalize") = false, py::arg("with_lidar") = true,
           py::arg("image_width") = 0, py::arg("image_height") = 0, py::arg("stats_path") = "")
      .def("__len__", &NativeDataset::size)
      .def("get", &get_item, py::arg("index"))
      .def("sequences", [](const NativeDataset& ds) {
        py::list out;
        for (const auto& s : ds.dataset().sequences()) {
          py::dict d;
          d["name"] = s.name;
          d["path"] = s.path;
          d["task_group"] = s.task_group;
          d["samples"] = s.kept.size();
          out.append(d);
        }
        return out;
      })
      .def_readonly("last_data_ptrs", &NativeDataset::last_data_ptrs);
  m.def("component_names", [] {
    py::dict d;
    d["state"] = std::vector<std::string>(kStateNames.begin(), kStateNames.end());
    d["action"] = std::vector<std::string>(kActionNames.begin(), kActionNames.end());
    return d;
  });
  m.def("cpp_loader_batches", &cpp_loader_batches, py::arg("dataset"), py::arg("batch_size") = 1,
        py::arg("workers") = 1, py::arg("max_batches") = 0);
}

}  // namespace sensvla::python
