#include "recap/common/version.h"

namespace recap::common {

const char* RecapVersion() { return RECAP_VERSION; }

}  // namespace recap::common
