/* TimeEvent3: the TimeEvent model (common/model_timeevent.h) as an FMI 3.0 Model
 * Exchange FMU (switched, step_events are Int32). */
#define ME_FMI3 1
#define ME_IDENTIFIER "TimeEvent3"
#define ME_GUID "{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0023}"
#include "model_timeevent.h"
