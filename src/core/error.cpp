// Out-of-line throw helpers keep exception construction out of hot inline code.
#include "core/error.h"

namespace sensvla {

void throw_bad_input(const std::string& message) { throw Error(Error::Kind::BadInput, message); }
void throw_internal(const std::string& message) { throw Error(Error::Kind::Internal, message); }

}  // namespace sensvla
