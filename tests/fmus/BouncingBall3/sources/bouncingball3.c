/* BouncingBall3: the BouncingBall model (common/model_bouncingball.h) as an
 * FMI 3.0 Model Exchange FMU (impacts is Int32). */
#define ME_FMI3 1
#define ME_IDENTIFIER "BouncingBall3"
#define ME_GUID "{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0013}"
#include "model_bouncingball.h"
