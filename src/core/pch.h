// Precompiled header for translation units that use LibTorch. Only heavy,
// stable headers belong here; project headers do not.
#pragma once
#include <torch/torch.h>
