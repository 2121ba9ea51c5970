"""The graph's wire, the bottom layer: topic names and QoS, the plant-controller signals, message
translation, sample assembly and node process lifetime. Every node imports it; it imports no
package of this project."""
