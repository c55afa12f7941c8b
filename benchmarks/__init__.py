"""What ``nxtsim bench`` measures: one module per part, each exposing functions returning figures."""
