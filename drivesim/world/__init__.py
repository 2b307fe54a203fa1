"""The world's moving and lit parts: traffic and its lane changes, traffic lights, walkers,
weather, headlights, the vehicle model and the town's colours."""
