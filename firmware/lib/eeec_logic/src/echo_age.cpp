#include "echo_age.h"

namespace eeec {

const uint16_t EchoAge::NONE;
const uint16_t EchoAge::MAX;

}  // namespace eeec
