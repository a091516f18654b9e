"""Goal inference from driving: which parking spot is the car heading for? (report Fig. 1c)"""

from ppl_ige.models.common.lazy import lazy_exports

__all__ = [
    "ParkingCosts", "ParkTask", "ParkingScene", "parking_model", "plan_all_spots",
    "synthetic_drive", "infer_online", "infer_enumerate", "settling_frame", "entropy",
    "default_scene",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "ParkingScene": ".model",
    "parking_model": ".model",
    "plan_all_spots": ".model",
    "infer_enumerate": ".model",
    "infer_online": ".model",
    "synthetic_drive": ".model",
    "entropy": ".model",
    "settling_frame": ".model",
    "observations_from": ".model",
    "default_scene": ".model",
    "ParkingCosts": ".model",
    "ParkTask": ".model",
})
