"""Road geometry and routes as tensors: lanes, routes, the route tracker, the sparse route plan."""
