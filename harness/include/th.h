/* Tricept harness, all of it: the core (status, CLDK, path, controller), the simulation
 * and the batched workspace evaluation.
 * A controller needs only the core headers; see docs/embedding.md. */
#ifndef TH_H
#define TH_H

#include "th_status.h"
#include "th_dk.h"
#include "th_cldk.h"
#include "th_path.h"
#include "th_ctrl.h"
#include "th_monitor.h"
#include "th_sim.h"
#include "th_workspace.h"

#endif /* TH_H */
