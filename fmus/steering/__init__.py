"""Steering unit: rack, housing and steering wheel with compliant stick-slip friction (thesis Ch. 5)."""
