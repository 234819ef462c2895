#include <stddef.h>

#include "th_status.h"

th_status th_status_message(int status, const char** message) {
  static const char* const text[] = {
      "ok",
      "a required pointer is NULL",
      "an input is NaN or infinite",
      "a leg length, r, wrist angle or passive joint's swing is outside the model's limits",
      "the Jacobian is singular or below the conditioning threshold",
      "an option, gain or time step is out of its valid range",
      "a quaternion is not of unit norm",
      "a generated function reported failure",
      "the result came out non-finite",
      "an output buffer or fixed-size table is too small",
      "two direct-kinematics solutions within the limits are too close to tell apart",
      "no direct-kinematics solution is within the model's limits for these leg lengths",
      "a sensor failed for longer than the supervisor's hold budget: stop (brake)",
  };
  if (message == NULL) {
    return TH_E_NULL;
  }
  if ((status < 0) || ((unsigned int)status >= (unsigned int)(sizeof(text) / sizeof(text[0])))) {
    *message = "unknown status";
    return TH_E_PARAM;
  }
  *message = text[status];
  return TH_OK;
}
