"""Manual control: Linux joystick decoder (joystick.py), the original's gamepad mapping (translator.py),
keyboard key map (keyboard.py) and the manual/autonomous command switch with a deadman (switch.py).
rospy shells: joystick_node.py, translator_node.py, keyboard_node.py, switch_node.py.
"""
