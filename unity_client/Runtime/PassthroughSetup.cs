// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;
#if COURTSIDE_ARFOUNDATION
using UnityEngine.XR.ARFoundation;
#endif

namespace Courtside.Unity
{
    /// <summary>
    /// See-through rendering: the camera clears to transparent black. HoloLens 2's additive display shows black as
    /// see-through; on Quest 3 the alpha-0 clear lets passthrough show, which AR Foundation's ARCameraManager turns on
    /// (with Meta's OpenXR package and its "Meta Quest: Camera (Passthrough)" feature). The court's floor quad is
    /// hidden so only its lines, hoops and players are drawn over the room.
    /// </summary>
    [AddComponentMenu("Courtside/Passthrough Setup")]
    public sealed class PassthroughSetup : MonoBehaviour
    {
        public Camera xrCamera;
        public CourtView court;

        private void Start()
        {
            if (xrCamera == null) xrCamera = Camera.main;
            if (xrCamera != null)
            {
                xrCamera.clearFlags = CameraClearFlags.SolidColor;
                xrCamera.backgroundColor = new Color(0f, 0f, 0f, 0f);
#if COURTSIDE_ARFOUNDATION
                if (xrCamera.GetComponent<ARCameraManager>() == null) xrCamera.gameObject.AddComponent<ARCameraManager>();
#endif
            }
            if (court != null) court.drawFloor = false;
        }
    }
}
